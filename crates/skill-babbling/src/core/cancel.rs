//! A request from outside (a Ctrl-C, a notebook's stop button) to end long work early.

use crate::error::{Error, Result};
use std::sync::Arc;

/// Asks long work that is not an episode (a task's setup, such as the reach raster of a
/// 1000-joint arm) to stop early. Cheap to clone; the default never asks.
///
/// The babbling loop itself stops through its observers, after a whole episode; `Cancel` is
/// for the steps before the first one, which have no observers and may take a minute.
#[derive(Clone, Default)]
pub struct Cancel(Option<Arc<dyn Fn() -> bool + Send + Sync>>);

impl Cancel {
    /// A request that is never made.
    pub fn never() -> Cancel {
        Cancel(None)
    }

    /// A request made when `requested` returns true (it is polled, so it should be cheap).
    pub fn when(requested: impl Fn() -> bool + Send + Sync + 'static) -> Cancel {
        Cancel(Some(Arc::new(requested)))
    }

    /// Whether the stop was asked for.
    pub fn requested(&self) -> bool {
        self.0.as_ref().is_some_and(|f| f())
    }

    /// `Err(Error::Cancelled)` naming `during` once the stop was asked for.
    pub fn check(&self, during: &str) -> Result<()> {
        if self.requested() {
            Err(Error::Cancelled {
                during: during.into(),
            })
        } else {
            Ok(())
        }
    }
}

impl std::fmt::Debug for Cancel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() {
            "Cancel(when …)"
        } else {
            "Cancel(never)"
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicBool, Ordering};

    #[test]
    fn a_cancel_asks_only_once_its_flag_is_set() {
        assert!(Cancel::never().check("setup").is_ok());
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        let cancel = Cancel::when(move || f.load(Ordering::Relaxed));
        assert!(cancel.check("setup").is_ok());
        flag.store(true, Ordering::Relaxed);
        let e = cancel.clone().check("the reach raster").unwrap_err();
        assert!(matches!(e, Error::Cancelled { .. }));
        assert!(e.to_string().contains("the reach raster"), "{e}");
    }
}
