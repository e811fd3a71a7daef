//! Thread control: run work on a rayon pool of a chosen size (None: the global pool, all cores).
//! Results never depend on the size, since every work item has its own generator. Pools are
//! built once per size and reused (building one costs far more than a small query); only the
//! most recently used sizes are kept, so that callers cycling through sizes do not pile up threads.

use crate::error::{Error, Result};
use std::sync::{Arc, Mutex, OnceLock};

/// The most threads one call may ask for. More is a mistake (a count of grasps passed as the
/// thread count, say): starting thousands of threads takes seconds and they would stay alive.
pub const MAX_THREADS: usize = 256;

/// The pools kept for reuse, the most recently used sizes first; an older one is dropped (its
/// threads end once no call is using it).
const KEPT_POOLS: usize = 4;

type Pools = Mutex<Vec<(usize, Arc<rayon::ThreadPool>)>>;

fn pools() -> &'static Pools {
    static POOLS: OnceLock<Pools> = OnceLock::new();
    POOLS.get_or_init(Default::default)
}

fn pool(n: usize) -> Result<Arc<rayon::ThreadPool>> {
    let mut pools = pools().lock().unwrap_or_else(|e| e.into_inner());
    let entry = match pools.iter().position(|(size, _)| *size == n) {
        Some(i) => pools.remove(i),
        None => {
            let p = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| Error::Invalid(format!("cannot start {n} threads: {e}")))?;
            (n, Arc::new(p))
        }
    };
    let p = entry.1.clone();
    pools.insert(0, entry);
    pools.truncate(KEPT_POOLS);
    Ok(p)
}

/// Runs `f` on a pool of `threads` threads (1 to `MAX_THREADS`), or on the global pool when
/// `threads` is None.
pub fn with_threads<T: Send>(threads: Option<usize>, f: impl FnOnce() -> T + Send) -> Result<T> {
    match threads {
        None => Ok(f()),
        Some(n) if !(1..=MAX_THREADS).contains(&n) => Err(Error::Invalid(format!("threads must be between 1 and {MAX_THREADS}, got {n}"))),
        Some(n) => Ok(pool(n)?.install(f)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pool_has_the_size_asked_for_and_sizes_out_of_range_are_refused() {
        for n in [1, 3] {
            assert_eq!(with_threads(Some(n), rayon::current_num_threads).unwrap(), n);
        }
        for n in [0, MAX_THREADS + 1, 100_000] {
            let e = with_threads(Some(n), || ()).unwrap_err().to_string();
            assert!(e.contains(&format!("between 1 and {MAX_THREADS}")), "{e}");
        }
    }

    #[test]
    fn only_the_latest_sizes_keep_their_pools() {
        for n in 1..=12 {
            assert_eq!(with_threads(Some(n), rayon::current_num_threads).unwrap(), n);
        }
        // (other tests may use pools meanwhile: the bound holds whatever they do)
        let sizes: Vec<usize> = pools().lock().unwrap().iter().map(|(size, _)| *size).collect();
        assert!(sizes.len() <= KEPT_POOLS, "{sizes:?}");
    }
}
