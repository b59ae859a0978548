//! The suite's plan: its studies, each a set of trials with the task's settings and the
//! command that runs it alone.

use super::*;

/// How big the suite is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Size {
    /// The paper's trial counts and episode budgets.
    Paper,
    /// Every study with 2 trials (bin picking 1) and a few hundred episodes, 2 numbers of
    /// joints and 2 LASA shapes in the appendix: checks the whole pipeline in seconds; its
    /// numbers mean nothing.
    Quick,
}

/// What a study runs.
#[derive(Clone, Debug)]
pub enum Work {
    /// Sets of trials (one per learner, or one per LASA shape), run as one pool.
    Trials(Vec<TrialsPlan>),
    /// The scaling study of Sect. 4.3.
    Scaling(ScalingPlan),
}

/// One study of the suite: a folder of trials with the figures and rows it feeds.
#[derive(Clone, Debug)]
pub struct Study {
    /// Its folder's name under the suite's folder, e.g. `height-elbow-up`.
    pub id: String,
    /// What it is, e.g. "Height task, elbow-up start".
    pub title: String,
    /// Where the paper has it, e.g. "Sect. 4.1, Fig. 3".
    pub section: String,
    /// The command that runs this study alone (`OUT` stands for the suite's folder).
    pub command: String,
    /// Its trials.
    pub work: Work,
}

impl Study {
    /// Its folder.
    pub fn dir(&self, out: &Path) -> PathBuf {
        out.join(&self.id)
    }

    /// Its trial sets.
    pub fn plans(&self) -> Vec<&TrialsPlan> {
        match &self.work {
            Work::Trials(p) => p.iter().collect(),
            Work::Scaling(s) => s.groups.iter().map(|g| &g.trials).collect(),
        }
    }

    /// Its main settings in one line, e.g. "2000 episodes, R = 10, γ = 0.1, σ_act = 0.2 rad,
    /// elm (H = 250, …), evaluated every 10".
    pub fn settings(&self) -> Result<String> {
        let plans = self.plans();
        let c = plans[0].runs[0].config()?;
        let bin_noise = (
            c.task_setting("bin.weight_noise"),
            c.task_setting("bin.goal_noise"),
        );
        let noise = match (bin_noise, &self.work) {
            ((Some(w), Some(g)), _) => {
                format!("noise {w}·std(ω) on the weights and {g} rad on the goal")
            }
            (_, Work::Scaling(_)) => "σ_act = 0.2·√(10/N) rad".into(),
            (_, _) => format!("σ_act = {:.4} rad", c.sigma_act.unwrap_or(f64::NAN)),
        };
        let mut learners: Vec<String> = Vec::new();
        for p in &plans {
            let d = p.runs[0].config()?.learner()?.describe();
            if !learners.contains(&d) {
                learners.push(d);
            }
        }
        Ok(format!(
            "{} episodes, R = {}, γ = {}, {noise}, {}, evaluated every {}",
            c.episodes,
            c.rollouts,
            c.gamma,
            learners.join(" and "),
            c.eval_every
        ))
    }

    /// The episodes of all its trials.
    pub fn episodes(&self) -> Result<u64> {
        let mut sum = 0;
        for p in self.plans() {
            for r in &p.runs {
                sum += r.config()?.episodes;
            }
        }
        Ok(sum)
    }
}

/// The studies of the suite, planned in one folder.
#[derive(Clone, Debug)]
pub struct ReproducePlan {
    /// The suite's folder.
    pub out: PathBuf,
    /// How big.
    pub size: Size,
    /// The studies, in the order they run.
    pub studies: Vec<Study>,
    /// The LASA data's folder, if there is one.
    pub lasa_dir: Option<PathBuf>,
    /// Studies left out, with the reason (no LASA data).
    pub skipped: Vec<(String, String)>,
}

/// The report's sections: where the paper has the rows.
pub(super) const SECT_HEIGHT: &str = "Sect. 4.1: the height task (Figs. 3/4)";
pub(super) const SECT_TEN: &str = "Sect. 4.2: a 10-joint arm, ELM against LLM (Figs. 5/6)";
pub(super) const SECT_SCALING: &str = "Sect. 4.3: 10 to 50 joints (Figs. 7/8)";
pub(super) const SECT_VIA: &str = "Sect. 5.2: via-point motions (Figs. 9-11)";
pub(super) const SECT_BIN: &str = "Sect. 5.3: bin picking (Figs. 12-14)";

/// The study ids, as folder names.
pub(super) const HEIGHT_UP: &str = "height-elbow-up";
pub(super) const HEIGHT_NS: &str = "height-near-singular";
pub(super) const SCALING: &str = "scaling";
pub(super) const BIN: &str = "bin-picking";
pub(super) const LASA_ALL: &str = "lasa-all";

/// The built-in demonstrations and the LASA shapes of Sect. 5.2 (id, title, paper's error in
/// cm): the arc, S and M shapes, and the LASA shapes that match them (WShape mirrored is the M).
pub(super) const VIA_SHAPES: [(&str, &str); 3] = [("arc", "arc"), ("s", "S"), ("m", "M")];
pub(super) const LASA_SHAPES: [(&str, bool); 3] =
    [("Angle", false), ("Sshape", false), ("WShape", true)];

impl ReproducePlan {
    /// Plans the suite in `out`. Without `lasa_dir` (or with a folder that lacks a shape) the
    /// LASA studies are skipped, and [`ReproducePlan::skipped`] says so.
    pub fn new(out: &Path, size: Size, lasa_dir: Option<&Path>) -> Result<ReproducePlan> {
        let quick = size == Size::Quick;
        let trials = if quick { 2 } else { 10 };
        let mut studies = Vec::new();
        let trials_study = |id: &str, title: &str, section: &str, config: Config, n: usize| {
            // The paper's learner, whatever the presets' default.
            let config = Config {
                learner: LearnerKind::Elm,
                ..config
            }
            .resolve()?;
            let command = trials_command(&config, n, id)?;
            Ok::<Study, Error>(Study {
                id: id.into(),
                title: title.into(),
                section: section.into(),
                command,
                work: Work::Trials(vec![TrialsPlan::new(&config, n, &out.join(id))?]),
            })
        };

        // Sect. 4.1: the paper shows one run of 17 episodes; 10 trials give its spread.
        for (id, start, fig) in [
            (HEIGHT_UP, "elbow-up", "Fig. 3"),
            (HEIGHT_NS, "near-singular", "Fig. 4"),
        ] {
            let title = start;
            let mut config = Config::preset("arm-height")?;
            config.set_task_setting("start", toml::Value::String(start.into()))?;
            studies.push(trials_study(
                id,
                &format!("Height task, {title} start"),
                &format!("Sect. 4.1, {fig}"),
                config,
                trials,
            )?);
        }

        // Sects. 4.2-4.3: the scaling study; its 10-joint trials are those of Figs. 5/6 (the
        // same settings as `trials planar-arm --episodes 2000`, a test checks it).
        let mut base = Config::preset("planar-arm")?;
        base.episodes = if quick { 200 } else { SCALING_EPISODES };
        let dofs: &[usize] = if quick {
            &[10, 20]
        } else {
            &[10, 20, 30, 40, 50]
        };
        // The paper's two learners (the scaling study's own default adds the hybrid).
        let learners = [LearnerKind::Elm, LearnerKind::Llm];
        let scaling = ScalingPlan::new(&base, dofs, &learners, trials, &out.join(SCALING))?;
        studies.push(Study {
            id: SCALING.into(),
            title: "Planar arms of 10 to 50 joints, ELM and LLM".into(),
            section: "Sects. 4.2-4.3, Figs. 5-8".into(),
            command: format!(
                "skill-babbling scaling --dof {} --learner elm,llm --trials {trials} --episodes {} \
                 --out OUT/{SCALING}",
                dofs.iter()
                    .map(usize::to_string)
                    .collect::<Vec<_>>()
                    .join(","),
                base.episodes
            ),
            work: Work::Scaling(scaling),
        });

        // Sect. 5.2: via points, built-in demonstrations and LASA.
        let via_episodes = |c: &mut Config| {
            if quick {
                c.episodes = 300;
            }
        };
        for (shape, title) in VIA_SHAPES {
            let mut config = Config::preset("via-points")?;
            via_episodes(&mut config);
            set_via(
                &mut config,
                ViaSettings {
                    shape: shape.into(),
                    ..ViaSettings::default()
                },
            )?;
            studies.push(trials_study(
                &format!("via-{shape}"),
                &format!("Via points, built-in {title} shape"),
                "Sect. 5.2, Figs. 9-11",
                config,
                trials,
            )?);
        }
        let mut skipped = Vec::new();
        let lasa_ok = |dir: &Path, shape: &str| dir.join(format!("{shape}.mat")).is_file();
        for (shape, mirror) in LASA_SHAPES {
            let id = format!("via-lasa-{}", shape.to_lowercase());
            let Some(dir) = lasa_dir.filter(|d| lasa_ok(d, shape)) else {
                skipped.push((id, format!("no LASA data ({shape}.mat)")));
                continue;
            };
            let mut config = Config::preset("via-points")?;
            via_episodes(&mut config);
            set_via(&mut config, lasa_settings(dir, shape, mirror))?;
            let mirrored = if mirror { ", mirrored" } else { "" };
            studies.push(trials_study(
                &id,
                &format!("Via points, LASA {shape}{mirrored}"),
                "Sect. 5.2, Fig. 11",
                config,
                trials,
            )?);
        }

        // Sect. 5.3: the paper's 3 trials.
        let mut config = Config::preset("bin-picking")?;
        if quick {
            config.episodes = 200;
        }
        studies.push(trials_study(
            BIN,
            "Bin picking with the 7-joint KUKA LWR",
            "Sect. 5.3, Figs. 12-14",
            config,
            if quick { 1 } else { 3 },
        )?);

        // Appendix: every LASA shape, one trial each, evaluated at the start and the end only.
        match lasa_dir {
            Some(dir) if lasa::SHAPES.iter().all(|s| lasa_ok(dir, s)) => {
                let shapes: &[&str] = if quick {
                    &lasa::SHAPES[..2]
                } else {
                    &lasa::SHAPES
                };
                let mut plans = Vec::new();
                for shape in shapes {
                    let mut config = Config::preset("via-points")?;
                    via_episodes(&mut config);
                    config.eval_every = config.episodes;
                    set_via(&mut config, lasa_settings(dir, shape, false))?;
                    config.learner = LearnerKind::Elm;
                    let config = config.resolve()?;
                    plans.push(TrialsPlan::new(
                        &config,
                        1,
                        &out.join(LASA_ALL).join(shape),
                    )?);
                }
                studies.push(Study {
                    id: LASA_ALL.into(),
                    title: format!("Appendix: all {} LASA shapes", shapes.len()),
                    section: "Sect. 5.2 (extension)".into(),
                    command: format!(
                        "skill-babbling trials via-points --config OUT/{LASA_ALL}/SHAPE/settings.toml \
                         --trials 1 --out DIR"
                    ),
                    work: Work::Trials(plans),
                });
            }
            _ => skipped.push((LASA_ALL.into(), "no LASA data (30 MAT files)".into())),
        }
        Ok(ReproducePlan {
            out: out.to_path_buf(),
            size,
            studies,
            lasa_dir: lasa_dir.map(Path::to_path_buf),
            skipped,
        })
    }

    /// The episodes of all studies, for a progress bar.
    pub fn episodes(&self) -> Result<u64> {
        self.studies.iter().map(Study::episodes).sum()
    }
}

/// The scaling study's budget: Fig. 7's abscissa ends at 2000 episodes.
pub(super) const SCALING_EPISODES: u64 = 2000;

/// Sets the `[via]` table of a via-points study.
pub(super) fn set_via(config: &mut Config, via: ViaSettings) -> Result<()> {
    let value = toml::Value::try_from(via).map_err(|e| Error::Config(e.to_string()))?;
    config.set_task_setting("via", value)
}

/// The `[via]` settings of a via-points study, if it is one.
pub(super) fn via_of(config: &Config) -> Result<Option<ViaSettings>> {
    config
        .task_setting("via")
        .map(|v| {
            v.clone()
                .try_into()
                .map_err(|e| Error::Config(format!("the `[via]` settings: {e}")))
        })
        .transpose()
}

pub(super) fn lasa_settings(dir: &Path, shape: &str, mirror: bool) -> ViaSettings {
    ViaSettings {
        lasa_dir: Some(dir.to_path_buf()),
        lasa_shape: Some(shape.into()),
        mirror,
        ..ViaSettings::default()
    }
}

/// The `trials` command with the flags that give `config` from its preset.
pub(super) fn trials_command(config: &Config, trials: usize, id: &str) -> Result<String> {
    let kind = &config.experiment;
    let mut flags = String::new();
    if let Some(via) = via_of(config)? {
        match &via.lasa_shape {
            Some(s) => {
                flags.push_str(&format!(" --lasa-dir LASA --lasa-shape {s}"));
                if via.mirror {
                    flags.push_str(" --mirror");
                }
            }
            None => flags.push_str(&format!(" --shape {}", via.shape)),
        }
    }
    let preset = Config::preset(kind)?;
    // Always named: the paper's studies use the paper's learners whatever a task's default.
    flags.push_str(&format!(" --learner {}", config.learner.name()));
    if config.episodes != preset.episodes {
        flags.push_str(&format!(" --episodes {}", config.episodes));
    }
    if config.task_setting("start").is_some()
        && config.task_setting("start") != preset.task_setting("start")
    {
        // No flag sets the start: the study's own settings file does.
        flags.push_str(&format!(" --config OUT/{id}/settings.toml"));
    }
    Ok(format!(
        "skill-babbling trials {kind} --trials {trials}{flags} --out OUT/{id}"
    ))
}
