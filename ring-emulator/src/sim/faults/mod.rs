//! Fault schedules: what goes wrong, where and when, in robot seconds.
//!
//! One fault is written `KIND:TARGET@SECONDS[+DURATION]` (`loopy run
//! --fault`, repeatable); a file of such lines (`--faults FILE`, `#` starts
//! a comment) holds a schedule for combinations:
//!
//! | kind | target | duration | what happens |
//! |---|---|---|---|
//! | `reboot` | cell | none | the cell restarts with a fresh state |
//! | `silent` | cell | needed | the cell sends nothing for the duration (it still ticks) |
//! | `cut` | link | needed | link LINK, between cell LINK and cell LINK+1, carries nothing |
//! | `dead` | cell | none | the cell goes silent for good |
//! | `poison` | cell | none | the cell sends one CRC-valid frame with out-of-range values |
//! | `servo-silent` | cell | needed | the cell's servo does not answer |
//! | `servo-alert` | cell | none | the servo raises Overload and drops its torque, as an XM430 does |
//!
//! [`inject::FaultInjector`] applies a schedule to a running ring;
//! `measure::recovery::Recovery` measures, per fault, the steps lost and the
//! time until the ring is back in the pattern of a clean run with the same
//! seed.
//!
//! Every fault either acts and is reported, or is refused before the run:
//! times and durations within [`TIME_BOUND`] and [`DURATION_BOUND`], a
//! time that leaves the run a tick to act in ([`ticks`]), at most
//! [`MAX_FAULTS`] faults, a file of at most [`MAX_FILE_BYTES`].

use std::fmt;
use std::path::Path;
use std::str::FromStr;

use cell_firmware::Bound;

use crate::bounded::read_to_string_within;
use crate::limits::MAX_SECONDS;

pub mod inject;
pub mod ticks;

pub use inject::FaultInjector;
pub use ticks::RunTicks;

/// When a fault may start, s (the run's own length bounds it further).
pub const TIME_BOUND: Bound<f64> = Bound::closed(0.0, MAX_SECONDS);
/// How long a lasting fault may last, s (the longest run).
pub const DURATION_BOUND: Bound<f64> = Bound::<f64>::positive_to(MAX_SECONDS);
/// Most faults in one run: each becomes an entry of up to 384 bytes in
/// `summary.json` (`output::budget::FAULT_ENTRY_BYTES`).
pub const MAX_FAULTS: usize = 10_000;
/// Largest `--faults` file, bytes: [`MAX_FAULTS`] lines of up to 100
/// characters with their comments.
pub const MAX_FILE_BYTES: u64 = 1_000_000;

/// What goes wrong; the names scripts use are strum's (`"servo-silent"`).
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    PartialOrd,
    Ord,
    Hash,
    strum::EnumString,
    strum::IntoStaticStr,
    strum::VariantArray,
)]
#[strum(serialize_all = "kebab-case")]
pub enum FaultKind {
    /// The cell restarts with a fresh state.
    Reboot,
    /// The cell sends nothing for a while.
    Silent,
    /// A link carries nothing for a while.
    Cut,
    /// The cell goes silent for good.
    Dead,
    /// The cell sends one CRC-valid frame with out-of-range values.
    Poison,
    /// The cell's servo does not answer for a while.
    ServoSilent,
    /// The servo raises a hardware alert (overload) and drops its torque.
    ServoAlert,
}

impl FaultKind {
    /// The name scripts use.
    pub fn name(self) -> &'static str {
        self.into()
    }

    /// Every kind's name, in the order of the table above.
    fn names() -> String {
        <FaultKind as strum::VariantArray>::VARIANTS
            .iter()
            .map(|k| k.name())
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// Whether the fault lasts (`+DURATION` is required) or is one event
    /// (`+DURATION` is refused).
    pub fn lasts(self) -> bool {
        matches!(
            self,
            FaultKind::Silent | FaultKind::Cut | FaultKind::ServoSilent
        )
    }

    /// What the target number names: a cell, or a link.
    pub fn target_is_link(self) -> bool {
        self == FaultKind::Cut
    }
}

/// One fault of a schedule.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fault {
    /// What goes wrong.
    pub kind: FaultKind,
    /// The cell, or for `cut` the link (between cell TARGET and TARGET+1).
    pub target: usize,
    /// When, in robot seconds from the start.
    pub at_s: f64,
    /// For how long (0 for one-off faults).
    pub duration_s: f64,
}

impl Fault {
    /// When the fault is over: `at_s + duration_s`.
    pub fn end_s(&self) -> f64 {
        self.at_s + self.duration_s
    }

    /// Checks the fault against a ring of `cells` cells and the ticks of
    /// its run; returns the tick it acts before.
    pub fn check(&self, cells: usize, run: &RunTicks) -> Result<u64, FaultError> {
        if self.target >= cells {
            return Err(FaultError::Target {
                fault: *self,
                cells,
            });
        }
        run.start_tick(self.at_s).ok_or(FaultError::AfterRun {
            fault: *self,
            last_tick_s: run.last_tick_s(),
        })
    }
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}@{}", self.kind.name(), self.target, self.at_s)?;
        if self.kind.lasts() {
            write!(f, "+{}", self.duration_s)?;
        }
        Ok(())
    }
}

/// A fault that cannot be read or cannot happen in this run.
#[derive(Debug, thiserror::Error)]
pub enum FaultError {
    /// Not of the form `KIND:TARGET@SECONDS[+DURATION]`.
    #[error(
        "fault {text:?} is not KIND:TARGET@SECONDS[+DURATION], e.g. reboot:5@100 or cut:3@50+2"
    )]
    Syntax {
        /// The text.
        text: String,
    },
    /// An unknown kind.
    #[error("unknown fault kind {name:?} (expected one of {kinds})", kinds = FaultKind::names())]
    Kind {
        /// The name given.
        name: String,
    },
    /// A target that is not a whole number.
    #[error("fault target {text:?} is not a cell or link number (0, 1, 2, ...)")]
    TargetNumber {
        /// The text.
        text: String,
    },
    /// A time or duration that is not a number of seconds within its
    /// bound ([`TIME_BOUND`], [`DURATION_BOUND`]).
    #[error(
        "fault {what} {text:?} must be {bound} (seconds)",
        bound = if *what == "duration" { DURATION_BOUND } else { TIME_BOUND }
    )]
    Seconds {
        /// Which one: "time" or "duration".
        what: &'static str,
        /// The text.
        text: String,
    },
    /// A lasting fault without `+DURATION`.
    #[error("a {name} fault lasts: give its duration, e.g. {name}:3@10+2", name = kind.name())]
    NeedsDuration {
        /// The kind.
        kind: FaultKind,
    },
    /// A one-off fault with `+DURATION`.
    #[error("a {name} fault is one event: drop the +DURATION, e.g. {name}:3@10", name = kind.name())]
    NoDuration {
        /// The kind.
        kind: FaultKind,
    },
    /// The target is not in the ring.
    #[error(
        "fault {fault}: {what} {} is not in the ring ({what}s 0 to {})",
        fault.target,
        cells.saturating_sub(1),
        what = if fault.kind.target_is_link() { "link" } else { "cell" }
    )]
    Target {
        /// The fault.
        fault: Fault,
        /// Cells (and links) in the ring.
        cells: usize,
    },
    /// The fault starts after the run's last tick has started: it would
    /// never act.
    #[error("fault {fault} starts after the run ends: {}", match last_tick_s {
        Some(last) => format!(
            "its time must be {}, the run's last tick starting at {last} s",
            Bound::closed(0.0, *last)
        ),
        None => "the run has no tick".to_string(),
    })]
    AfterRun {
        /// The fault.
        fault: Fault,
        /// When the run's last tick starts, s (`None`: the run has none).
        last_tick_s: Option<f64>,
    },
    /// More faults than [`MAX_FAULTS`].
    #[error(
        "too many faults (at least {count}): the number of faults must be {}",
        Bound::whole(0, MAX_FAULTS)
    )]
    TooMany {
        /// Faults given.
        count: usize,
    },
    /// A line of a schedule file.
    #[error("{file}:{line}")]
    Line {
        /// The file.
        file: String,
        /// Line number, from 1.
        line: usize,
        /// What is wrong with it.
        #[source]
        error: Box<FaultError>,
    },
    /// The schedule file could not be read.
    #[error("cannot read the fault schedule {file}")]
    Read {
        /// The file.
        file: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// Faults need the frames of fidelity mode.
    #[error("faults need --mode fidelity: fast mode exchanges states directly, without frames, links or servo buses")]
    NeedsFidelity,
    /// A reboot of a cell that runs as firmware in QEMU (the host cannot
    /// restart it in the middle of a run).
    #[error(
        "fault {fault}: cell {} runs as firmware in QEMU, which the host cannot restart mid-run (leave it out of --qemu-cells)",
        fault.target
    )]
    QemuReboot {
        /// The fault.
        fault: Fault,
    },
}

fn seconds(what: &'static str, text: &str, above_zero: bool) -> Result<f64, FaultError> {
    let bad = || FaultError::Seconds {
        what,
        text: text.to_string(),
    };
    let v: f64 = text.trim().parse().map_err(|_| bad())?;
    let bound = if above_zero {
        DURATION_BOUND
    } else {
        TIME_BOUND
    };
    bound.contains(v).then_some(v).ok_or_else(bad)
}

impl FromStr for Fault {
    type Err = FaultError;

    fn from_str(text: &str) -> Result<Fault, FaultError> {
        let syntax = || FaultError::Syntax {
            text: text.to_string(),
        };
        let (name, rest) = text.trim().split_once(':').ok_or_else(syntax)?;
        let kind: FaultKind = name.trim().parse().map_err(|_| FaultError::Kind {
            name: name.trim().to_string(),
        })?;
        let (target, when) = rest.split_once('@').ok_or_else(syntax)?;
        let target = target
            .trim()
            .parse::<usize>()
            .map_err(|_| FaultError::TargetNumber {
                text: target.trim().to_string(),
            })?;
        let (at, duration) = match when.split_once('+') {
            Some((at, d)) => (at, Some(d)),
            None => (when, None),
        };
        let at_s = seconds("time", at, false)?;
        let duration_s = match (kind.lasts(), duration) {
            (true, Some(d)) => seconds("duration", d, true)?,
            (true, None) => return Err(FaultError::NeedsDuration { kind }),
            (false, Some(_)) => return Err(FaultError::NoDuration { kind }),
            (false, None) => 0.0,
        };
        Ok(Fault {
            kind,
            target,
            at_s,
            duration_s,
        })
    }
}

/// Faults in time order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FaultSchedule {
    faults: Vec<Fault>,
}

impl FaultSchedule {
    /// A schedule of `faults`, sorted by start time (stable).
    pub fn new(mut faults: Vec<Fault>) -> Self {
        faults.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
        FaultSchedule { faults }
    }

    /// Reads a schedule file of at most [`MAX_FILE_BYTES`]: one fault per
    /// line, `#` to the end of a line is a comment, blank lines are skipped.
    pub fn read(path: &Path) -> Result<Vec<Fault>, FaultError> {
        let file = path.display().to_string();
        let text = read_to_string_within(path, MAX_FILE_BYTES, "a --faults file");
        let text = text.map_err(|source| FaultError::Read {
            file: file.clone(),
            source,
        })?;
        Self::parse_lines(&file, &text)
    }

    /// The faults of a schedule file's text.
    pub fn parse_lines(file: &str, text: &str) -> Result<Vec<Fault>, FaultError> {
        let mut faults = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let line = line.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let error = |e| FaultError::Line {
                file: file.to_string(),
                line: i + 1,
                error: Box::new(e),
            };
            if faults.len() == MAX_FAULTS {
                return Err(error(FaultError::TooMany {
                    count: MAX_FAULTS + 1,
                }));
            }
            faults.push(line.parse().map_err(error)?);
        }
        Ok(faults)
    }

    /// Checks the schedule against a ring of `cells` cells and the ticks
    /// of its run; returns the tick each fault acts before.
    pub fn check(&self, cells: usize, run: &RunTicks) -> Result<Vec<u64>, FaultError> {
        if self.faults.len() > MAX_FAULTS {
            return Err(FaultError::TooMany {
                count: self.faults.len(),
            });
        }
        self.faults.iter().map(|f| f.check(cells, run)).collect()
    }

    /// The faults, in time order.
    pub fn faults(&self) -> &[Fault] {
        &self.faults
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.faults.is_empty()
    }
}

#[cfg(test)]
mod tests;
