//! The thread pool of the batch calls, safe across `fork`.
//!
//! A process made by `fork` (multiprocessing's and `concurrent.futures.ProcessPoolExecutor`'s
//! default start method on Linux before Python 3.14) inherits the parent's memory but none of
//! its threads: a rayon pool created in the parent would look alive in the child and every job
//! given to it would wait forever. The extension therefore keeps its own pool, tagged with the
//! id of the process that built it, and builds a new one when it finds itself in another
//! process. Every computation with the GIL released runs inside this pool (`install`), so the
//! library's own parallel loops (workspace, identification) use it too. Its size is rayon's
//! default: `RAYON_NUM_THREADS` if set, else one thread per core.

use std::sync::{Arc, Mutex};

use pyo3::Python;
use rayon::{ThreadPool, ThreadPoolBuilder};

/// The pool and the process it belongs to.
static POOL: Mutex<Option<(u32, Arc<ThreadPool>)>> = Mutex::new(None);

/// This process's pool (`None` if the system refused threads: the caller then runs serially).
fn pool() -> Option<Arc<ThreadPool>> {
    let pid = std::process::id();
    let mut slot = POOL.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some((owner, pool)) = slot.as_ref() {
        if *owner == pid {
            return Some(pool.clone());
        }
    }
    // A pool of the parent process: its threads do not exist here, and dropping it would try
    // to signal them; forget it instead.
    if let Some((_, stale)) = slot.take() {
        std::mem::forget(stale);
    }
    let pool = Arc::new(ThreadPoolBuilder::new().build().ok()?);
    *slot = Some((pid, pool.clone()));
    Some(pool)
}

/// `f()` with the GIL released, inside this process's thread pool.
pub fn detached<T: Send>(py: Python<'_>, f: impl FnOnce() -> T + Send) -> T {
    py.detach(|| match pool() {
        Some(pool) => pool.install(f),
        None => f(),
    })
}
