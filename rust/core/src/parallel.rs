//! Thread control: run work on a rayon pool of a chosen size (None: the global pool, all cores).
//! Results never depend on the size, since every work item has its own generator.

use crate::error::{Error, Result};

/// Runs `f` on a pool of `threads` threads, or on the global pool when `threads` is None.
pub fn with_threads<T: Send>(threads: Option<usize>, f: impl FnOnce() -> T + Send) -> Result<T> {
    match threads {
        None => Ok(f()),
        Some(0) => Err(Error::Invalid("threads must be at least 1".into())),
        Some(n) => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| Error::Invalid(format!("cannot start {n} threads: {e}")))?;
            Ok(pool.install(f))
        }
    }
}
