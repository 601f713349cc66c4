//! Arbitrary bytes as a flight CSV file: read it, and fly a table that parses.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| sins_fuzz::flight_csv(data));
