//! The row of a time-series CSV: the time, then the vectors of each series at one index (the
//! histories', the Earth-fixed errors', the sensor truth's).
use nalgebra::Vector3;

/// A row of a time-series CSV: the time, then the vector at `i` of each series in turn (`N` is
/// `1 + 3 * series.len()`).
pub(crate) fn time_row<const N: usize>(t_s: f64, series: &[&Vec<Vector3<f64>>], i: usize) -> [f64; N] {
    let mut row = [0.0; N];
    row[0] = t_s;
    for (k, s) in series.iter().enumerate() {
        row[1 + 3 * k..4 + 3 * k].copy_from_slice(s[i].as_slice());
    }
    row
}
