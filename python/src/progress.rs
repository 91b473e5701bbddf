//! Progress from Rust to a Python callable (the package passes a tqdm bar's updater when tqdm
//! is importable): called with the fraction done in [0, 1], the GIL taken only for the call.

use pyo3::prelude::*;

/// A Python callable `f(fraction)`, or nothing.
pub struct Progress(Option<Py<PyAny>>);

impl Progress {
    /// Wraps `callback` (`None`: no progress).
    pub fn new(callback: Option<Py<PyAny>>) -> Self {
        Self(callback)
    }

    /// Reports `fraction`; an exception of the callback is printed, not propagated (the
    /// computation goes on: a progress bar must not end a run).
    pub fn report(&self, fraction: f64) {
        if let Some(cb) = &self.0 {
            Python::with_gil(|py| {
                if let Err(e) = cb.call1(py, (fraction,)) {
                    e.print(py);
                }
            });
        }
    }
}
