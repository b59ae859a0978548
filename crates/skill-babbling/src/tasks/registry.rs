//! The tasks by name: the built-in ones (registered below, one line each) and any a user
//! registers at run time with [`Registry::register`].

use super::task::{DynTask, Task};
use crate::error::{Error, Result};
use std::sync::{Arc, OnceLock, PoisonError, RwLock};

/// The tasks known to this process, in the order they were registered.
pub struct Registry {
    tasks: RwLock<Vec<Arc<dyn DynTask>>>,
}

/// The task of the scaling study (Sect. 4.3), which varies its `dof` setting.
pub const SCALED_TASK: &str = "planar-arm";

/// The built-in tasks, in the paper's order: one line a task.
fn builtin() -> Vec<Arc<dyn DynTask>> {
    #[allow(unused_mut)]
    let mut tasks: Vec<Arc<dyn DynTask>> = vec![
        Arc::new(super::planar_arm::ArmHeightTask),
        Arc::new(super::planar_arm::PlanarArmTask),
        Arc::new(super::via_points::ViaPointsTask),
    ];
    #[cfg(feature = "bin-picking")]
    tasks.push(Arc::new(super::bin_picking::BinPickingTask));
    #[cfg(feature = "bin-picking")]
    tasks.push(Arc::new(super::lwr_reach::LwrReachTask));
    tasks
}

/// The process's registry of tasks, with the built-in ones.
pub fn registry() -> &'static Registry {
    static REGISTRY: OnceLock<Registry> = OnceLock::new();
    REGISTRY.get_or_init(|| Registry {
        tasks: RwLock::new(builtin()),
    })
}

impl Registry {
    /// Adds `task`; a task of the same name is an error (tasks are never replaced, so that a
    /// run's settings always mean one task).
    pub fn register(&self, task: impl Task) -> Result<()> {
        self.register_dyn(Arc::new(task))
    }

    /// [`Registry::register`] for a task already behind the object-safe [`DynTask`] (a
    /// binding's own tasks).
    pub fn register_dyn(&self, task: Arc<dyn DynTask>) -> Result<()> {
        let mut tasks = self.tasks.write().unwrap_or_else(PoisonError::into_inner);
        let name = task.name();
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-') {
            return Err(Error::setting(
                "task name",
                format!("`{name}`"),
                "letters, digits and `-` (it names run folders and command-line arguments)",
            ));
        }
        if tasks.iter().any(|t| t.name() == name) {
            return Err(Error::Config(format!(
                "a task named `{name}` is registered already"
            )));
        }
        tasks.push(task);
        Ok(())
    }

    /// The task named `name`; an unknown name is an error listing the known ones.
    pub fn get(&self, name: &str) -> Result<Arc<dyn DynTask>> {
        let tasks = self.tasks.read().unwrap_or_else(PoisonError::into_inner);
        tasks
            .iter()
            .find(|t| t.name() == name)
            .cloned()
            .ok_or_else(|| {
                let known: Vec<String> = tasks.iter().map(|t| format!("`{}`", t.name())).collect();
                Error::setting(
                    "experiment",
                    format!("`{name}`"),
                    format!("one of {}", known.join(", ")),
                )
            })
    }

    /// Every registered task, in order.
    pub fn all(&self) -> Vec<Arc<dyn DynTask>> {
        self.tasks
            .read()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }

    /// The names of every registered task, in order.
    pub fn names(&self) -> Vec<&'static str> {
        self.all().iter().map(|t| t.name()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_tasks_are_found_and_names_are_unique() {
        let r = registry();
        for name in ["arm-height", "planar-arm", "via-points"] {
            assert_eq!(r.get(name).unwrap().name(), name);
        }
        let err = r.get("planar-armm").unwrap_err().to_string();
        assert!(
            err.contains("`planar-armm`") && err.contains("`planar-arm`"),
            "{err}"
        );
        let err = r.register(super::super::planar_arm::PlanarArmTask);
        assert!(err.unwrap_err().to_string().contains("registered already"));
    }
}
