//! The one recorder every job measures with: `loopy run` on the emulated
//! ring, `loopy drive` on the robot, `loopy analyze` on a recording. It
//! takes samples of the cells' world positions (and joint angles, for the
//! animation), keeps the settled window, and finishes into the
//! `summary.json` of the run.
//!
//! The settled window starts at the first sample at or after
//! [`RecorderConfig::window_from`] (after that sample is taken): the
//! rotation rates are the tracker's exact window means from there, and the
//! lobe count, turning distance and closure offset are taken over the
//! samples from there on.

use std::collections::BTreeMap;

use cell_firmware::Params;
use nalgebra::Point2;

use super::modes::{omega_mc_analytic, omega_mc_discrete};
use super::shape::{regular_polygon, turning_distance};
use super::tracker::{Sample, Tracker, TrackerConfig, WindowSummary};
use super::MetricsError;
use crate::body::BodyConfig;
use crate::output::animation::Animation;
use crate::output::scene::SceneFrame;
use crate::output::summary::{PhysicsInfo, Summary, MODEL_EMULATOR, SCHEMA_VERSION};
use crate::sim::link::LinkErrors;
use crate::sim::servo::BusErrors;

/// Robot seconds between metric samples.
pub const SAMPLE_DT: f64 = 0.02;

/// How a [`Recorder`] measures.
#[derive(Clone, Debug, PartialEq)]
pub struct RecorderConfig {
    /// Number of cells.
    pub cells: usize,
    /// Robot time at which the settled window starts.
    pub window_from: f64,
    /// Samples kept for the figures (the tracker's series).
    pub capacity: usize,
}

/// What a job knows of its run that the samples do not tell.
#[derive(Clone, Debug)]
pub struct RunAbout<'a> {
    /// Name of the preset the parameters came from.
    pub preset: &'a str,
    /// The parameters at the end of the run, by name ([`params_map`]);
    /// empty when unknown (a recording).
    pub params: BTreeMap<String, f64>,
    /// The transport speed `v` and grid spacing `s` for the analytic
    /// omega_mc ([`transport`]); NaN when unknown, which leaves the
    /// analytic values unmeasured (`null`).
    pub transport: (f64, f64),
    /// `"fidelity"`, `"fast"`, `"robot"` or `"recording"`.
    pub mode: &'a str,
    /// Robot seconds covered.
    pub seconds: f64,
    /// Wall-clock seconds it took.
    pub wall_s: f64,
    /// Neighbour-link errors.
    pub link_errors: LinkErrors,
    /// Servo-bus errors.
    pub servo_bus: BusErrors,
    /// The model that made (or reconstructed) the motion
    /// ([`physics_info`] of the body for emulated rings).
    pub physics: PhysicsInfo,
    /// Remarks for the summary.
    pub notes: Vec<String>,
}

/// A finished recording: the summary, the samples and the animation.
#[derive(Debug)]
pub struct Measured {
    /// What `summary.json` holds.
    pub summary: Summary,
    /// The tracker's samples, for the figures.
    pub samples: Vec<Sample>,
    /// The frames for `ring.html`, if the recorder kept them.
    pub animation: Option<Animation>,
}

/// Samples in, a summary out (see the module docs).
#[derive(Debug)]
pub struct Recorder {
    tracker: Tracker,
    window_from: f64,
    in_window: bool,
    /// The regular N-gon the turning distance is measured against.
    reference: Vec<Point2<f64>>,
    turning: Vec<f64>,
    closure: Vec<f64>,
    animation: Option<Animation>,
    frame: Vec<[f64; 2]>,
}

impl Recorder {
    /// A recorder for `cfg.cells >= 3` cells.
    pub fn new(cfg: &RecorderConfig) -> Result<Recorder, MetricsError> {
        let tracker = Tracker::new(
            cfg.cells,
            TrackerConfig {
                mode: None,
                capacity: cfg.capacity,
            },
        )?;
        Ok(Recorder {
            tracker,
            window_from: cfg.window_from,
            in_window: false,
            reference: regular_polygon(cfg.cells),
            turning: Vec::new(),
            closure: Vec::new(),
            animation: None,
            frame: Vec::with_capacity(cfg.cells),
        })
    }

    /// Also keep the frames of an animation.
    pub(crate) fn with_animation(mut self, animation: Animation) -> Self {
        self.animation = Some(animation);
        self
    }

    /// One sample at robot time `t`: the world positions of the cells (m)
    /// and their joint angles (rad, for the animation). Returns the
    /// tracker's sample (none for the first one).
    pub fn sample(
        &mut self,
        t: f64,
        positions: &[Point2<f64>],
        angles: &[f64],
    ) -> Result<Option<Sample>, MetricsError> {
        self.sample_in_world(t, positions, angles, SceneFrame::default)
    }

    /// [`Recorder::sample`], with the world at this sample for the
    /// animation (`world` is called only for a frame it keeps).
    pub fn sample_in_world(
        &mut self,
        t: f64,
        positions: &[Point2<f64>],
        angles: &[f64],
        world: impl FnOnce() -> SceneFrame,
    ) -> Result<Option<Sample>, MetricsError> {
        let s = self.tracker.push(t, positions)?;
        if t >= self.window_from {
            if !self.in_window {
                self.tracker.start_window();
                self.in_window = true;
            }
            if let Ok(d) = turning_distance(positions, &self.reference) {
                self.turning.push(d);
            }
        }
        if let Some(anim) = &mut self.animation {
            self.frame.clear();
            self.frame.extend(positions.iter().map(|p| [p.x, p.y]));
            anim.push_in_world(t, &self.frame, angles, world);
        }
        Ok(s)
    }

    /// A gap in the samples: the frames until the next sample were excluded
    /// (see [`Tracker::gap`]).
    pub fn gap(&mut self) {
        self.tracker.gap();
    }

    /// The closure offset of the body at the latest sample (rad per joint:
    /// how far the goals were from closing the loop); averaged over the
    /// settled window.
    pub fn closure_offset(&mut self, offset: f64) {
        if self.in_window {
            self.closure.push(offset);
        }
    }

    /// The tracker (cell angles, the latest sample).
    pub fn tracker(&self) -> &Tracker {
        &self.tracker
    }

    /// Starts a window at the latest sample now (for jobs that measure in
    /// steps, such as the experiments; give them `window_from` = infinity).
    pub fn start_window(&mut self) {
        self.tracker.start_window();
    }

    /// Exact means from the window start to the latest sample.
    pub fn window_summary(&self) -> Option<WindowSummary> {
        self.tracker.window_summary()
    }

    /// Ends the run: the summary of the settled window.
    pub fn finish(self, about: RunAbout<'_>) -> Measured {
        let samples: Vec<Sample> = self.tracker.series().copied().collect();
        let lobes = most_common_lobes(
            samples
                .iter()
                .filter(|s| s.t >= self.window_from)
                .map(|s| s.lobes),
        );
        let n = self.reference.len();
        let (v, s) = about.transport;
        let rot = Rotation::new(v, n, s, lobes, self.tracker.window_summary());
        let summary = Summary {
            cells: n as u32,
            preset: about.preset.to_string(),
            params: about.params,
            seconds: about.seconds,
            mode: about.mode.to_string(),
            lobes: lobes as u32,
            omega_mc_analytic: rot.omega_mc_analytic,
            omega_mc_discrete: rot.omega_mc_discrete,
            omega_mc: rot.omega_mc,
            omega_me: rot.omega_me,
            omega_ce: rot.omega_ce,
            turning_distance: mean_or_nan(&self.turning),
            real_time_factor: about.seconds / about.wall_s.max(1e-9),
            link_errors: about.link_errors,
            physics: about.physics,
            closure_offset_rad: mean_or_nan(&self.closure),
            schema_version: SCHEMA_VERSION,
            notes: about.notes,
            servo_bus: about.servo_bus,
            servo_alerts: BTreeMap::new(),
            chemistry: None,
            faults: Vec::new(),
            source: None,
            world: None,
        };
        Measured {
            summary,
            samples,
            animation: self.animation,
        }
    }
}

/// The summary's rotation fields: the analytic and discrete omega_mc for
/// `lobes`, and the measured window means (NaN when there is no window).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rotation {
    /// The paper's 2 pi v / (N s), signed as the module docs say.
    pub omega_mc_analytic: f64,
    /// The central difference's phase speed for `lobes` (0 without lobes).
    pub omega_mc_discrete: f64,
    /// Measured, rad/s.
    pub omega_mc: f64,
    /// Measured, rad/s.
    pub omega_me: f64,
    /// Measured, rad/s.
    pub omega_ce: f64,
}

impl Rotation {
    /// From the ring's `v`, `n`, `s`, its settled lobe count and window.
    pub fn new(v: f64, n: usize, s: f64, lobes: usize, window: Option<WindowSummary>) -> Self {
        Rotation {
            omega_mc_analytic: omega_mc_analytic(v, n, s),
            omega_mc_discrete: if lobes > 0 {
                omega_mc_discrete(v, n, s, lobes)
            } else {
                0.0
            },
            omega_mc: window.map_or(f64::NAN, |w| w.omega_mc),
            omega_me: window.map_or(f64::NAN, |w| w.omega_me),
            omega_ce: window.map_or(f64::NAN, |w| w.omega_ce),
        }
    }
}

/// The most common of the lobe counts `lobes` (ties: fewer lobes; 0 when
/// there are none). Any count: a ring of N cells has up to N / 2 lobes.
pub fn most_common_lobes(lobes: impl IntoIterator<Item = usize>) -> usize {
    let mut counts = std::collections::BTreeMap::<usize, usize>::new();
    for l in lobes {
        *counts.entry(l).or_default() += 1;
    }
    counts
        .iter()
        .max_by_key(|&(&k, &c)| (c, std::cmp::Reverse(k)))
        .map_or(0, |(&k, _)| k)
}

/// The mean of `x`, NaN when empty (an unmeasured value, not zero).
pub(crate) fn mean_or_nan(x: &[f64]) -> f64 {
    if x.is_empty() {
        f64::NAN
    } else {
        x.iter().sum::<f64>() / x.len() as f64
    }
}

/// `v` and `s` of `p`, for [`RunAbout::transport`].
pub fn transport(p: &Params) -> (f64, f64) {
    (f64::from(p.v), f64::from(p.s))
}

/// The parameters as a name -> value map, in the paper's names.
pub fn params_map(p: &Params) -> BTreeMap<String, f64> {
    let mut m: BTreeMap<String, f64> = Params::KEYS
        .iter()
        .filter_map(|k| p.get(k).map(|v| (k.to_string(), f64::from(v))))
        .collect();
    m.insert("cells".into(), f64::from(p.cells));
    m
}

/// How the body model is named in summaries and captions.
pub fn physics_info(body: &BodyConfig) -> PhysicsInfo {
    PhysicsInfo {
        friction: <&str>::from(body.friction).into(),
        servo: <&str>::from(body.servo).into(),
        link_length_m: body.link_length,
        model: MODEL_EMULATOR.to_string(),
        world: None,
    }
}

#[cfg(test)]
mod tests {
    use super::most_common_lobes;

    #[test]
    fn the_most_common_lobe_count_has_no_cap_and_ties_take_fewer() {
        assert_eq!(most_common_lobes([800, 800, 799, 3]), 800);
        assert_eq!(most_common_lobes([5, 4, 4, 5]), 4);
        assert_eq!(most_common_lobes([]), 0);
    }
}
