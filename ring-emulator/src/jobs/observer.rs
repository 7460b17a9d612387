//! A run's measurements and trace on a thread of their own, beside the
//! ring: the ring's thread copies each observed pose into a [`Frame`], and
//! the observer turns it into metric samples and trace rows, in order. The
//! files and the summary are the same bytes as on one thread, and the ring
//! gains the time the metrics and the number formatting took (figures in
//! docs/scaling.md).

use std::sync::mpsc::{sync_channel, SyncSender};

use nalgebra::Point2;

use super::error::{metrics_at, JobError};
use super::run::{as_arrays, dir_error};
use crate::measure::Recorder;
use crate::output::scene::SceneFrame;
use crate::output::TraceFile;
use crate::sim::Ring;
use crate::world::WorldRecorder;

/// Frames in flight at most: the ring runs at most this far ahead of the
/// observer, and memory stays bounded (a frame holds a pose).
const IN_FLIGHT: usize = 8;

/// One observed pose of the ring.
pub(super) struct Frame {
    t: f64,
    positions: Vec<Point2<f64>>,
    angles: Vec<f64>,
    /// A metric sample: the world's scene, and the closure offset (none
    /// for the initial pose, as the one-thread loop had it).
    sample: Option<(SceneFrame, Option<f64>)>,
    /// A trace row: the world's sample columns.
    trace: Option<Vec<f64>>,
}

impl Frame {
    /// The initial pose: the first sample (without a closure offset) and,
    /// with `trace`, the first trace row.
    pub(super) fn initial(ring: &Ring, trace: bool) -> Frame {
        let mut f = Frame::of(ring, true, trace);
        if let Some((_, closure)) = &mut f.sample {
            *closure = None;
        }
        f
    }

    /// The ring's pose now, for a metric sample and/or a trace row.
    pub(super) fn of(ring: &Ring, sample: bool, trace: bool) -> Frame {
        let body = ring.body();
        Frame {
            t: ring.time_s(),
            positions: body.positions().to_vec(),
            angles: body.joint_angles().to_vec(),
            sample: sample.then(|| {
                let scene = body
                    .world()
                    .map(crate::world::draw::scene_frame)
                    .unwrap_or_default();
                (scene, Some(body.closure_offset()))
            }),
            trace: trace.then(|| {
                let mut values = Vec::new();
                WorldRecorder::push_sample_values(body, &mut values);
                values
            }),
        }
    }
}

/// The observer's side: what it holds, and the first error it met (it
/// observes nothing after it).
struct Observing {
    recorder: Recorder,
    trace: Option<TraceFile>,
    trace_name: &'static str,
    pts: Vec<[f64; 2]>,
    error: Option<JobError>,
}

impl Observing {
    /// Takes one frame; false once an error has stopped it.
    fn take(&mut self, f: Frame) -> bool {
        if self.error.is_some() {
            return false;
        }
        if let Some((scene, closure)) = f.sample {
            if let Err(e) = self
                .recorder
                .sample_in_world(f.t, &f.positions, &f.angles, || scene)
            {
                self.error = Some(metrics_at(f.t)(e));
                return false;
            }
            if let Some(c) = closure {
                self.recorder.closure_offset(c);
            }
        }
        if let (Some(values), Some(tr)) = (&f.trace, &mut self.trace) {
            as_arrays(&f.positions, &mut self.pts);
            if let Err(e) = tr.push(f.t, &self.pts, &f.angles, values) {
                self.error = Some(dir_error(self.trace_name, e));
                return false;
            }
        }
        true
    }
}

/// Runs `body` with an observer thread for `recorder` and `trace`: `body`
/// hands it frames through the [`Observer`] it is given. Returns what
/// `body` returned, the recorder and the trace; an error of the observer
/// (it came first in robot time) wins over one of `body`.
pub(super) fn with_observer<T>(
    recorder: Recorder,
    trace: Option<TraceFile>,
    trace_name: &'static str,
    body: impl FnOnce(&mut Observer) -> Result<T, JobError>,
) -> Result<(T, Recorder, Option<TraceFile>), JobError> {
    let mut state = Observing {
        recorder,
        trace,
        trace_name,
        pts: Vec::new(),
        error: None,
    };
    let (result, state) = std::thread::scope(|s| {
        let (tx, rx) = sync_channel::<Frame>(IN_FLIGHT);
        let worker = std::thread::Builder::new()
            .name("loopy-observer".into())
            .spawn_scoped(s, move || {
                for f in rx {
                    if !state.take(f) {
                        break;
                    }
                }
                state
            })
            .map_err(JobError::ObserverThread)?;
        let mut observer = Observer { frames: Some(tx) };
        let result = body(&mut observer);
        drop(observer);
        let state = worker.join().map_err(|_| JobError::ObserverStopped)?;
        Ok::<_, JobError>((result, state))
    })?;
    if let Some(e) = state.error {
        return Err(e);
    }
    Ok((result?, state.recorder, state.trace))
}

/// The ring's side of the observer.
pub(super) struct Observer {
    /// `None` once the observer has stopped.
    frames: Option<SyncSender<Frame>>,
}

impl Observer {
    /// Hands `frame` over; false when the observer has stopped at an error
    /// (the error comes back from [`with_observer`]).
    pub(super) fn send(&mut self, frame: Frame) -> bool {
        let sent = self
            .frames
            .as_ref()
            .is_some_and(|tx| tx.send(frame).is_ok());
        if !sent {
            self.frames = None;
        }
        sent
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measure::recorder::RecorderConfig;

    fn frame(t: f64, n: usize, x: f64) -> Frame {
        let positions = (0..n)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / n as f64;
                Point2::new(x + a.cos(), a.sin())
            })
            .collect();
        Frame {
            t,
            positions,
            angles: vec![std::f64::consts::TAU / n as f64; n],
            sample: Some((SceneFrame::default(), Some(0.0))),
            trace: None,
        }
    }

    fn recorder(n: usize) -> Recorder {
        Recorder::new(&RecorderConfig {
            cells: n,
            window_from: 0.0,
            capacity: 16,
        })
        .unwrap()
    }

    /// Every frame reaches the recorder, in order.
    #[test]
    fn the_observer_takes_every_frame() {
        let (sent, recorder, trace) = with_observer(recorder(6), None, "trace.csv", |o| {
            Ok((0..5).all(|k| o.send(frame(0.02 * k as f64, 6, 0.001 * k as f64))))
        })
        .unwrap();
        assert!(sent && trace.is_none());
        // The first frame gives no sample (there is no rate yet).
        let times: Vec<f64> = recorder.tracker().series().map(|s| s.t).collect();
        let sent_times: Vec<f64> = (1..5).map(|k| 0.02 * k as f64).collect();
        assert_eq!(times, sent_times);
    }

    /// The observer's first error comes back, in place of the ring's
    /// result, and it takes nothing after it.
    #[test]
    fn the_observers_first_error_comes_back_and_stops_it() {
        let mut refused = None;
        let e = with_observer(recorder(6), None, "trace.csv", |o| {
            o.send(frame(0.0, 6, 0.0));
            o.send(frame(0.02, 6, f64::NAN));
            // The observer may still be taking the NaN frame: send until
            // it has stopped.
            refused = (2..10_000).find(|&k| !o.send(frame(0.02 * k as f64, 6, 0.0)));
            Ok(())
        })
        .map(|_| ())
        .unwrap_err();
        assert!(e.to_string().contains("t = 0.020 s"), "{e}");
        assert!(refused.is_some(), "a send after the error is refused");
    }
}
