//! The tasks on the command line: the experiment's name checked against the registry, and
//! every registered task's shortcut flags (`--dof 20`, `--shape s`) plus `--set KEY=VALUE`
//! for any task setting, so that a newly registered task needs nothing here.

use anyhow::{Result, bail};
use clap::builder::{PossibleValue, PossibleValuesParser};
use clap::{Arg, ArgAction, ArgMatches, Command, FromArgMatches};
use skill_babbling::experiments::config::Config;
use skill_babbling::tasks::{FlagKind, TaskFlag, registry};

/// The experiment argument: a registered task's name, with the tasks listed in the help.
pub fn task_name() -> PossibleValuesParser {
    PossibleValuesParser::new(
        registry()
            .all()
            .into_iter()
            .map(|t| PossibleValue::new(t.name()).help(t.about())),
    )
}

/// Every exploration strategy's name, with its help.
pub fn strategy_name() -> PossibleValuesParser {
    PossibleValuesParser::new(
        skill_babbling::strategies::StrategyKind::ALL
            .into_iter()
            .map(|k| PossibleValue::new(k.name()).help(k.about())),
    )
}

/// Every registered task's flags, each flag once (the first task that declares it gives
/// its help), in registration order.
fn all_flags() -> Vec<TaskFlag> {
    let mut flags: Vec<TaskFlag> = Vec::new();
    for task in registry().all() {
        for f in task.flags() {
            if !flags.iter().any(|g| g.flag == f.flag) {
                flags.push(f);
            }
        }
    }
    flags
}

/// The task flags as given: `(flag, value)` in the order of [`all_flags`], then the
/// `--set` pairs.
#[derive(Clone, Debug, Default)]
pub struct TaskFlags {
    given: Vec<(&'static str, String)>,
    set: Vec<String>,
}

impl FromArgMatches for TaskFlags {
    fn from_arg_matches(m: &ArgMatches) -> Result<Self, clap::Error> {
        let mut given = Vec::new();
        for f in all_flags() {
            match f.kind {
                FlagKind::Switch => {
                    if m.get_flag(f.flag) {
                        given.push((f.flag, "true".to_string()));
                    }
                }
                FlagKind::Integer | FlagKind::Text => {
                    if let Some(v) = m.get_one::<String>(f.flag) {
                        given.push((f.flag, v.clone()));
                    }
                }
            }
        }
        let set = m
            .get_many::<String>("set")
            .map(|v| v.cloned().collect())
            .unwrap_or_default();
        Ok(TaskFlags { given, set })
    }

    fn update_from_arg_matches(&mut self, m: &ArgMatches) -> Result<(), clap::Error> {
        *self = TaskFlags::from_arg_matches(m)?;
        Ok(())
    }
}

impl clap::Args for TaskFlags {
    fn augment_args(mut cmd: Command) -> Command {
        for f in all_flags() {
            let arg = Arg::new(f.flag).long(f.flag).help(f.help);
            cmd = cmd.arg(match f.kind {
                FlagKind::Switch => arg.action(ArgAction::SetTrue),
                FlagKind::Integer => arg.allow_negative_numbers(true).value_name("N"),
                FlagKind::Text => arg.value_name("VALUE"),
            });
        }
        cmd.arg(
            Arg::new("set")
                .long("set")
                .value_name("KEY=VALUE")
                .action(ArgAction::Append)
                .help(
                    "Set any of the task's settings, as in its settings file (e.g. --set dof=20, \
                     --set via.jerk_alpha=50); repeatable",
                ),
        )
    }

    fn augment_args_for_update(cmd: Command) -> Command {
        TaskFlags::augment_args(cmd)
    }
}

impl TaskFlags {
    /// Whether no task flag was given.
    pub fn is_empty(&self) -> bool {
        self.given.is_empty() && self.set.is_empty()
    }

    /// The flags given, as written (`--dof`, `--set`).
    pub fn given(&self) -> Vec<String> {
        let mut out: Vec<String> = self.given.iter().map(|(f, _)| format!("--{f}")).collect();
        if !self.set.is_empty() {
            out.push("--set".into());
        }
        out
    }

    /// Writes the flags into the task settings of `config` (checked when it is resolved). A
    /// flag of another task is an error naming the tasks it applies to.
    pub fn apply(&self, config: &mut Config) -> Result<()> {
        let own = config.task()?.flags();
        for (flag, value) in &self.given {
            let Some(f) = own.iter().find(|f| f.flag == *flag) else {
                let owners: Vec<&str> = registry()
                    .all()
                    .iter()
                    .filter(|t| t.flags().iter().any(|f| f.flag == *flag))
                    .map(|t| t.name())
                    .collect();
                bail!(
                    "--{flag} applies to {} only, not to {}",
                    owners.join(", "),
                    config.experiment
                );
            };
            let value = match f.kind {
                FlagKind::Switch => toml::Value::Boolean(true),
                FlagKind::Text => toml::Value::String(value.clone()),
                FlagKind::Integer => match value.parse::<u64>() {
                    Ok(v) if v <= i64::MAX as u64 => toml::Value::Integer(v as i64),
                    _ => bail!(
                        "invalid value `{value}` for --{flag}: must be a non-negative integer"
                    ),
                },
            };
            for clear in f.clears {
                config.clear_task_setting(clear);
            }
            config.set_task_setting(f.setting, value)?;
        }
        for pair in &self.set {
            let Some((key, text)) = pair.split_once('=') else {
                bail!("invalid value `{pair}` for --set: must be KEY=VALUE, e.g. --set dof=20");
            };
            let key = key.trim();
            // A TOML value (20, 0.5, true, "s", [1, 2]); anything else is taken as text.
            let value = format!("v = {}", text.trim())
                .parse::<toml::Table>()
                .ok()
                .and_then(|mut t| t.remove("v"))
                .unwrap_or_else(|| toml::Value::String(text.trim().to_string()));
            config.set_task_setting(key, value)?;
        }
        // A key that the task does not know is an error here, naming it.
        config.task()?.parse(&config.task)?;
        Ok(())
    }
}
