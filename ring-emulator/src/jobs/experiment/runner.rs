//! One continuous run of an experiment: the ring, its recorder and the
//! block rows of `timeseries.csv`.

use nalgebra::Point2;

use super::{light, CellPath, Kind, Resolved, Row, BLOCK_DT, SAMPLE_DT};
use crate::jobs::error::{metrics_at, JobError};
use crate::jobs::guard::Stop;
use crate::measure::recorder::RecorderConfig;
use crate::measure::{
    exterior_angles, most_common_lobes, tangential_speeds, turning_distance_to_regular, Recorder,
    Sample, TipValleySpeeds,
};
use crate::sim::Ring;

/// What the settled half of a step collects.
#[derive(Default)]
pub(super) struct StepAcc {
    pub(super) mc: Vec<f64>,
    pub(super) me: Vec<f64>,
    pub(super) amplitude: Vec<f64>,
    pub(super) turning: Vec<f64>,
    lobe_counts: Vec<usize>,
}

impl StepAcc {
    /// The most common lobe count (ties: fewer lobes).
    pub(super) fn lobes(&self) -> usize {
        most_common_lobes(self.lobe_counts.iter().copied())
    }
}

/// One continuous run: the ring, its recorder and the block rows.
pub(super) struct Runner<'a> {
    pub(super) ring: Ring,
    pub(super) recorder: Recorder,
    run: usize,
    sample_every: u64,
    block_every: u64,
    pub(super) failed: usize,
    pub(super) rows: Vec<Row>,
    block: Block,
    stop: &'a Stop,
    ticks_done: u64,
    until_sample: u64,
    /// light: every cell's reading, set before each tick.
    readings: Option<Vec<f32>>,
}

#[derive(Default)]
struct Block {
    n: usize,
    mc: f64,
    me: f64,
    ce: f64,
    ce_std: f64,
}

/// Whether the experiment's world has a light of its own.
fn lit_world(spec: &Resolved<'_>) -> bool {
    spec.ring.world.as_ref().is_some_and(|w| w.light.is_some())
}

impl<'a> Runner<'a> {
    pub(super) fn new(spec: &'a Resolved<'a>, run: usize) -> Result<Self, JobError> {
        let stop = &spec.guard.stop;
        let ring = crate::jobs::memory::new_ring(spec.ring.clone(), spec.mode, false)?;
        let n = ring.len();
        let dt = f64::from(spec.ring.params.dt);
        // Windows are started by the steps, not at a set time.
        let recorder = Recorder::new(&RecorderConfig {
            cells: n,
            window_from: f64::INFINITY,
            capacity: 0,
        })
        .map_err(metrics_at(0.0))?;
        let sample_every = ((SAMPLE_DT / dt).round() as u64).max(1);
        let block_every = ((BLOCK_DT / (sample_every as f64 * dt)).round() as u64).max(1);
        let mut r = Runner {
            ring,
            recorder,
            run,
            sample_every,
            block_every,
            failed: 0,
            rows: Vec::new(),
            block: Block::default(),
            stop,
            ticks_done: 0,
            until_sample: sample_every,
            // A world's own light replaces the built-in gradient.
            readings: (spec.kind == Kind::Light && !lit_world(spec)).then(|| Vec::with_capacity(n)),
        };
        r.sample()?;
        Ok(r)
    }

    fn sample(&mut self) -> Result<Option<Sample>, JobError> {
        let t = self.ring.time_s();
        let body = self.ring.body();
        self.recorder
            .sample(t, body.positions(), body.joint_angles())
            .map_err(metrics_at(t))
    }

    /// One tick; returns the new sample if one was taken.
    fn tick(&mut self) -> Result<Option<Sample>, JobError> {
        if let Some(readings) = &mut self.readings {
            light::set_readings(&mut self.ring, readings)?;
        }
        self.ring.tick()?;
        self.ticks_done += 1;
        if self.ticks_done & 4095 == 0 {
            self.stop.check()?;
        }
        self.until_sample -= 1;
        if self.until_sample > 0 {
            return Ok(None);
        }
        self.until_sample = self.sample_every;
        self.sample()
    }

    /// Runs `seconds` of robot time, recording rows (and, with `acc`, the
    /// settled-half statistics).
    pub(super) fn advance(
        &mut self,
        seconds: f64,
        phase: &'static str,
        step: i64,
        value: f64,
        mut acc: Option<&mut StepAcc>,
    ) -> Result<(), JobError> {
        let dt = f64::from(self.ring.config().params.dt);
        let ticks = (seconds / dt).round() as u64;
        for _ in 0..ticks {
            let Some(s) = self.tick()? else { continue };
            let b = &mut self.block;
            b.n += 1;
            b.mc += s.omega_mc;
            b.me += s.omega_me;
            b.ce += s.omega_ce;
            b.ce_std += s.omega_ce_std;
            if let Some(a) = acc.as_deref_mut() {
                a.lobe_counts.push(s.lobes);
                a.amplitude.push(s.amplitude);
            }
            if b.n as u64 >= self.block_every {
                let k = b.n as f64;
                let td =
                    turning_distance_to_regular(self.ring.body().positions()).unwrap_or(f64::NAN);
                let row = Row {
                    run: self.run,
                    phase,
                    step,
                    t: s.t,
                    value,
                    omega_mc: b.mc / k,
                    omega_me: b.me / k,
                    omega_ce: b.ce / k,
                    omega_ce_std: b.ce_std / k,
                    lobes: s.lobes,
                    amplitude: s.amplitude,
                    turning_distance: td,
                    failed: self.failed,
                };
                if let Some(a) = acc.as_deref_mut() {
                    a.mc.push(row.omega_mc);
                    a.me.push(row.omega_me);
                    if td.is_finite() {
                        a.turning.push(td);
                    }
                }
                self.rows.push(row);
                self.block = Block::default();
            }
        }
        Ok(())
    }

    /// Keeps going until `cell` has turned once about the centroid (or
    /// `max_s` passed), recording its world path and tangential speed.
    pub(super) fn follow_cell(
        &mut self,
        cell: usize,
        max_s: f64,
        value: f64,
    ) -> Result<CellPath, JobError> {
        let dt = f64::from(self.ring.config().params.dt);
        let n = self.ring.len();
        let start_angle = self.recorder.tracker().cell_angles()[cell];
        let t_start = self.ring.time_s();
        let mut prev: Vec<Point2<f64>> = self.ring.body().positions().to_vec();
        let mut prev_t = t_start;
        let mut speeds = vec![0.0; n];
        let mut theta = vec![0.0; n];
        let mut path = CellPath {
            cell,
            value,
            ..CellPath::default()
        };
        let mut tip_valley = TipValleySpeeds::default();
        let ticks = (max_s / dt).round() as u64;
        for _ in 0..ticks {
            let Some(s) = self.tick()? else { continue };
            let cur = self.ring.body().positions();
            tangential_speeds(&prev, cur, s.t - prev_t, &mut speeds);
            path.xs.push(cur[cell].x);
            path.ys.push(cur[cell].y);
            path.speeds.push(speeds[cell]);
            exterior_angles(cur, &mut theta);
            tip_valley.add(&theta, &speeds, [cell]);
            prev.clear();
            prev.extend_from_slice(cur);
            prev_t = s.t;
            path.turned_rad = self.recorder.tracker().cell_angles()[cell] - start_angle;
            if path.turned_rad.abs() >= std::f64::consts::TAU {
                path.full_turn = true;
                break;
            }
        }
        path.seconds = self.ring.time_s() - t_start;
        path.ring = self
            .ring
            .body()
            .positions()
            .iter()
            .map(|p| [p.x, p.y])
            .collect();
        path.mean_speed_tips = tip_valley.tips();
        path.mean_speed_valleys = tip_valley.valleys();
        Ok(path)
    }
}
