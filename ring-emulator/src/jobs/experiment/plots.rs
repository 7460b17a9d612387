//! The experiment figures, in the style of the paper's.

use crate::jobs::error::JobError;
use crate::measure::recorder::physics_info;
use crate::measure::{kernel_width, omega_mc_analytic, smooth};
use crate::output::plot::{
    colors, line_png, omega_png, path_png, LinePlot, OmegaPlot, OmegaSeries, PathPlot, RightAxis,
    Series, StepWindow,
};
use crate::output::OutputDir;

use super::{ExperimentOutcome, Kind, Resolved, Row, StepResult, BLOCK_DT};

/// A label for a step value, e.g. `"v = -2"` or `"12 failed"`.
fn step_label(kind: Kind, v: f64) -> String {
    match kind {
        Kind::Failure => format!("{v}"),
        Kind::WaveSpeed => format!("v = {v}"),
        Kind::LobeSize => format!("β = {v}"),
        Kind::LobeCount => format!("γ_act = {v}"),
        Kind::Light => format!("k_light = {v}"),
    }
}

fn axis_label(kind: Kind) -> &'static str {
    match kind {
        Kind::WaveSpeed => "wave speed v",
        Kind::LobeSize => "inhibition rate β",
        Kind::LobeCount => "activator diffusion γ_act",
        Kind::Failure => "number of failed motors",
        Kind::Light => "light gain k_light (1/s)",
    }
}

/// What every figure of one run of an experiment shares.
struct RunFigures<'a> {
    spec: &'a Resolved<'a>,
    physics: String,
    /// failure: the order's name; `None` for the other experiments.
    order: Option<String>,
    steps: Vec<&'a StepResult>,
}

impl RunFigures<'_> {
    fn suffix(&self) -> String {
        self.order
            .as_ref()
            .map_or(String::new(), |o| format!("_{o}"))
    }

    fn title(&self, what: &str) -> String {
        format!(
            "{}{}: {what}{} cells, preset {}",
            self.spec.kind.name(),
            self.order
                .as_ref()
                .map_or(String::new(), |o| format!(" ({o})")),
            self.spec.ring.params.cells,
            self.spec.base.preset
        )
    }

    /// `omega*.png`: the three rates over the run's steps.
    fn omega(&self, dir: &mut OutputDir, rows: &[&Row]) -> Result<(), JobError> {
        let spec = self.spec;
        if rows.len() < 2 {
            return Ok(());
        }
        let n = spec.ring.params.cells as usize;
        let s = f64::from(spec.ring.params.s);
        let base_v = f64::from(spec.ring.params.v);
        let per_step = (spec.step_seconds / BLOCK_DT).round() as usize;
        let w = kernel_width(per_step, 0.05);
        let col = |f: fn(&Row) -> f64| smooth(&rows.iter().map(|r| f(r)).collect::<Vec<_>>(), w);
        let analytic = rows
            .iter()
            .map(|r| {
                let v = if spec.kind == Kind::WaveSpeed {
                    r.value
                } else {
                    base_v
                };
                omega_mc_analytic(v, n, s)
            })
            .collect();
        let plot = OmegaPlot {
            title: self.title(""),
            caption: format!(
                "{} mode; {}; smoothed over 5 % of a step; ±σ across cells; CCW +",
                spec.mode.name(),
                self.physics
            ),
            t: rows.iter().map(|r| r.t).collect(),
            omega_mc: OmegaSeries::new(col(|r| r.omega_mc)),
            omega_me: OmegaSeries::new(col(|r| r.omega_me)),
            omega_ce: OmegaSeries::with_sigma(col(|r| r.omega_ce), col(|r| r.omega_ce_std)),
            omega_mc_analytic: analytic,
            steps: self
                .steps
                .iter()
                .map(|st| StepWindow {
                    t0: st.t0,
                    t1: st.t1,
                    label: if spec.kind == Kind::Failure && st.step % 6 != 0 {
                        String::new()
                    } else {
                        step_label(spec.kind, st.value)
                    },
                })
                .collect(),
            ..OmegaPlot::default()
        };
        let p = dir.partial_path(&format!("omega{}.png", self.suffix()))?;
        omega_png(&p, &plot)?;
        Ok(())
    }

    /// The step means of the rates against the stepped value.
    fn rate_series(&self) -> Vec<Series> {
        let kind = self.spec.kind;
        let xs: Vec<f64> = self.steps.iter().map(|st| st.value).collect();
        let series = |label: &str, f: fn(&StepResult) -> (f64, f64), color| {
            let mut se = Series::new(
                label,
                xs.clone(),
                self.steps.iter().map(|st| f(st).0).collect(),
                color,
            );
            se.y_err = Some(self.steps.iter().map(|st| f(st).1).collect());
            se.fit = kind == Kind::WaveSpeed;
            se.line = kind != Kind::WaveSpeed;
            se
        };
        // failure: the cells' rotation only, since the pattern measures jump
        // by tens of times its size once limp joints dominate the shape (they
        // are in omega_*.png and steps.json).
        let ce = series(
            "ω_ce",
            |st| (st.omega_ce, st.omega_ce_std),
            colors::OMEGA_CE,
        );
        let mut all = if kind == Kind::Failure {
            vec![ce]
        } else {
            vec![
                series(
                    "ω_mc",
                    |st| (st.omega_mc, st.omega_mc_std),
                    colors::OMEGA_MC,
                ),
                series(
                    "ω_me",
                    |st| (st.omega_me, st.omega_me_std),
                    colors::OMEGA_ME,
                ),
                ce,
            ]
        };
        if kind == Kind::WaveSpeed {
            let mut a = Series::new(
                "ω_mc analytic −2πv/(Ns)",
                xs,
                self.steps.iter().map(|st| st.omega_mc_analytic).collect(),
                colors::OMEGA_MC,
            );
            a.markers = false;
            a.dashed = true;
            all.push(a);
        }
        all
    }

    /// The right axis of the step-means figure: turning distance (failure)
    /// or lobes.
    fn right_axis(&self) -> Option<RightAxis> {
        let xs: Vec<f64> = self.steps.iter().map(|st| st.value).collect();
        match self.spec.kind {
            Kind::Failure => Some(RightAxis {
                y_label: "turning distance (rad)".into(),
                series: vec![Series::new(
                    "turning distance",
                    xs,
                    self.steps.iter().map(|st| st.turning_distance).collect(),
                    colors::PALETTE[3],
                )],
            }),
            Kind::WaveSpeed => None,
            _ => Some(RightAxis {
                y_label: "lobes".into(),
                series: vec![Series::new(
                    "lobes",
                    xs,
                    self.steps.iter().map(|st| f64::from(st.lobes)).collect(),
                    colors::PALETTE[7],
                )],
            }),
        }
    }

    /// `omega_vs_*.png` or `failure*.png`: the step means.
    fn step_means(&self, dir: &mut OutputDir) -> Result<(), JobError> {
        let spec = self.spec;
        if self.steps.len() < 2 {
            return Ok(());
        }
        let name = match spec.kind {
            Kind::Failure => format!("failure{}.png", self.suffix()),
            k => format!("omega_vs_{}.png", k.param()),
        };
        let plot = LinePlot {
            title: self.title("step means, "),
            caption: format!(
                "{} mode; {}; means over the settled half of {} s steps; bars ±σ{}",
                spec.mode.name(),
                self.physics,
                spec.step_seconds,
                if spec.kind == Kind::Failure {
                    " across cells"
                } else {
                    ""
                }
            ),
            x_label: axis_label(spec.kind).into(),
            y_label: "angular velocity (rad/s, CCW +)".into(),
            series: self.rate_series(),
            right: self.right_axis(),
            ..LinePlot::default()
        };
        let p = dir.partial_path(&name)?;
        line_png(&p, &plot)?;
        Ok(())
    }
}

/// `path.png`: one cell's path over a turn (wave-speed).
fn path_figure(
    dir: &mut OutputDir,
    spec: &Resolved<'_>,
    physics: &str,
    path: &super::CellPath,
) -> Result<(), JobError> {
    if path.xs.len() < 2 {
        return Ok(());
    }
    let w = ((1.0 / super::SAMPLE_DT) as usize) | 1;
    let speeds = smooth(&path.speeds, w);
    let plot = PathPlot {
        title: format!(
            "cell {} over {}, v = {}",
            path.cell,
            if path.full_turn {
                "one full turn".to_string()
            } else {
                format!("{:.2} rad (no full turn)", path.turned_rad)
            },
            path.value
        ),
        caption: format!(
            "{} mode; {physics}; {:.0} s of robot time; speed smoothed over 1 s; grey: ring at the end",
            spec.mode.name(),
            path.seconds
        ),
        speed_label: "tangential speed (m/s, CCW +)".into(),
        ring: Some(path.ring.clone()),
        ..PathPlot::default()
    };
    let p = dir.partial_path("path.png")?;
    path_png(&p, &path.xs, &path.ys, &speeds, &plot)?;
    Ok(())
}

/// Writes every figure of the experiment into `dir`.
pub(super) fn write_figures(
    dir: &mut OutputDir,
    spec: &Resolved<'_>,
    out: &ExperimentOutcome,
) -> Result<(), JobError> {
    let physics = physics_info(&spec.ring.body).describe();
    let runs: Vec<(usize, Option<String>)> = if spec.kind == Kind::Failure {
        spec.orders
            .iter()
            .enumerate()
            .map(|(i, o)| (i, Some(o.name().to_string())))
            .collect()
    } else {
        vec![(0, None)]
    };
    for (run, order) in runs {
        let rows: Vec<&Row> = out
            .rows
            .iter()
            .filter(|r| r.run == run && r.phase == "step")
            .collect();
        let figures = RunFigures {
            spec,
            physics: physics.clone(),
            steps: out.steps.iter().filter(|st| st.mode == order).collect(),
            order,
        };
        figures.omega(dir, &rows)?;
        figures.step_means(dir)?;
    }
    if let Some(path) = &out.path {
        path_figure(dir, spec, &physics, path)?;
    }
    if spec.kind == Kind::Light {
        super::light::drift_figure(dir, spec, &physics, &out.steps)?;
    }
    Ok(())
}
