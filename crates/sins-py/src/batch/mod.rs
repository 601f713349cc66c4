//! `sins.run_batch`: N runs of one scenario with N sets of sensor errors, on all cores (rayon) with
//! the interpreter released, driven from a worker thread. Rows run in chunks of about
//! `CHUNK_SECONDS`, after each of which the calling thread calls the progress callback; it also
//! checks for Ctrl-C every 0.05 s and then stops the rows running through their cancel flag.
//!
//! Files: `inputs` (the checks of the arguments: `on_error`, `progress`, the shape of `params`, the
//! memory the output needs, the rows' values), `engine` (the job the rows share and how they run),
//! `run` (`sins.run_batch` and its chunks on the worker thread), `result` (`sins.BatchResult`, its
//! CSV and frames, and the `_batch_from_parts` of the distributed batch).
mod engine;
mod inputs;
mod result;
mod run;

pub(crate) use result::{_batch_from_parts, BatchResult};
pub(crate) use run::run_batch;
