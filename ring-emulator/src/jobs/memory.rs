//! What a run holds per cell, so that a ring too large for the machine is
//! refused before it starts (naming the bytes it would need).
//!
//! The figures count the per-cell vectors of the data structures a run
//! allocates, in 8-byte words; `loopy bench --scale` prints the peak RSS
//! beside them, and a test holds the measured growth below the estimate.

use cell_firmware::CellConfig;

use crate::body::BodyConfig;
use crate::sim::Mode;

/// 8-byte words per cell in the body: `body/mod.rs` (8 `f64` and 2 points,
/// 12), the closure's shape (4), the compliant model (6) and its O(N) solve
/// (`articulated.rs`: a link vector, a metric column, a pivot, a row of the
/// four unknowns, a bias, four responses and a right-hand side, 16). Every
/// body keeps the compliant solve, since a limp joint switches to it.
const BODY_WORDS: u64 = 12 + 4 + 6 + 16;
/// 8-byte words per friction point: its local and world positions (4), the
/// compliant model's coefficient, speed and position (4) and the IRLS
/// weight (1).
const POINT_WORDS: u64 = 4 + 4 + 1;
/// 8-byte words per cell in the metrics: the tracker's 16 vectors, the
/// recorder's reference and frame (6), the FFT scratch of a turning
/// distance (7 vectors and two half spectra, 9) and a trace row (2).
const METRIC_WORDS: u64 = 16 + 6 + 9 + 2;
/// Bytes per cell in the ring: three morphogens and their next values
/// (`f32`), torque and enable flags, goal ticks and goals.
const RING_BYTES: u64 = 6 * 4 + 1 + 1 + 4 + 8;
/// What a run needs whatever its size: the program, the per-sample series
/// and the output buffers.
const BASE_BYTES: u64 = 64 << 20;

/// Bytes `ring.html`'s frames hold for a ring of `cells` cells: a position
/// and a value per drawn cell and frame, for up to twice the page's frame
/// count before every other frame is dropped. The page draws at most
/// `MAX_DRAWN_POINTS` points, so a ring beyond a thousand cells holds about
/// 28.8 MB whatever its size.
pub fn animation_bytes(cells: u64) -> u64 {
    use crate::output::animation::{Animation, MAX_DRAWN_POINTS};
    let frames = Animation::new("", "").max_frames as u64;
    let points = cells.saturating_mul(frames).min(MAX_DRAWN_POINTS as u64);
    2 * points * (16 + 8)
}

/// Bytes per cell of a fast run of `body`, without `ring.html`'s frames.
pub fn fast_run_bytes_per_cell(body: &BodyConfig) -> u64 {
    // The joint itself is a friction point besides the link's own.
    let points = body.friction_points_per_link as u64 + 1;
    let state = 8 * (BODY_WORDS + points * POINT_WORDS + METRIC_WORDS) + RING_BYTES;
    // The cells' configurations, built once at the start.
    state + std::mem::size_of::<CellConfig>() as u64
}

/// Bytes per cell of a run in `mode`: a fast run's, and in fidelity mode
/// each cell's node besides (`sim::fidelity::node_bytes`, about 17.5 kB).
pub fn run_bytes_per_cell(mode: Mode, body: &BodyConfig) -> u64 {
    fast_run_bytes_per_cell(body)
        + match mode {
            Mode::Fidelity => crate::sim::fidelity::node_bytes(),
            Mode::Fast => 0,
        }
}

/// Bytes a run in `mode` of `cells` cells of `body` needs, about;
/// `animation`: with an output directory (`ring.html` keeps its frames in
/// memory until the end).
pub fn run_bytes(cells: u64, mode: Mode, body: &BodyConfig, animation: bool) -> u64 {
    let frames = if animation { animation_bytes(cells) } else { 0 };
    BASE_BYTES
        .saturating_add(cells.saturating_mul(run_bytes_per_cell(mode, body)))
        .saturating_add(frames)
}

/// The memory available to a new run (`MemAvailable` in `/proc/meminfo`),
/// or `None` where the system does not say.
pub fn available_bytes() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    mem_available(&text)
}

/// `MemAvailable` of a `/proc/meminfo` text, in bytes.
fn mem_available(meminfo: &str) -> Option<u64> {
    let line = meminfo.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

/// A run too large for the memory there is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "--cells {cells}: a {mode} run of {cells} cells needs about {need} bytes ({per_cell} per cell, \
     {frames} for ring.html's frames), more than the {available} bytes of memory available \
     (MemAvailable)"
)]
pub struct TooLittleMemory {
    /// Cells asked for.
    pub cells: u64,
    /// The run's mode, `fast` or `fidelity`.
    pub mode: &'static str,
    /// Bytes the run would need.
    pub need: u64,
    /// Bytes per cell in that.
    pub per_cell: u64,
    /// Bytes in that for `ring.html`'s frames (0 without outputs).
    pub frames: u64,
    /// Bytes available.
    pub available: u64,
}

/// Refuses a run in `mode` of `cells` cells that would need more than
/// `available` bytes (`None`: unknown, not refused).
pub fn check_fits(
    cells: u64,
    mode: Mode,
    body: &BodyConfig,
    animation: bool,
    available: Option<u64>,
) -> Result<(), TooLittleMemory> {
    let need = run_bytes(cells, mode, body, animation);
    match available {
        Some(available) if need > available => Err(TooLittleMemory {
            cells,
            mode: mode.into(),
            need,
            per_cell: run_bytes_per_cell(mode, body),
            frames: if animation { animation_bytes(cells) } else { 0 },
            available,
        }),
        _ => Ok(()),
    }
}

/// A new ring of `cfg` in `mode`, refused first when it would need more
/// memory than is available ([`check_fits`]; `animation`: the run keeps
/// `ring.html`'s frames).
pub fn new_ring(
    cfg: crate::sim::RingConfig,
    mode: Mode,
    animation: bool,
) -> Result<crate::sim::Ring, super::JobError> {
    check_fits(
        u64::from(cfg.params.cells),
        mode,
        &cfg.body,
        animation,
        available_bytes(),
    )?;
    Ok(crate::sim::Ring::new(cfg, mode)?)
}

/// Peak resident memory of this process so far (`VmHWM` in
/// `/proc/self/status`), in bytes.
pub fn peak_rss_bytes() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = text.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ring_larger_than_memory_is_refused_with_the_bytes_it_needs() {
        let meminfo = "MemTotal:  1000 kB\nMemAvailable:    2048 kB\n";
        assert_eq!(mem_available(meminfo), Some(2 << 20));
        assert_eq!(mem_available("MemTotal: 5 kB\n"), None);
        let body = BodyConfig::default();
        let per_cell = fast_run_bytes_per_cell(&body);
        let e = check_fits(50_000_000, Mode::Fast, &body, true, Some(1 << 30)).unwrap_err();
        let frames = animation_bytes(50_000_000);
        assert_eq!(e.need, BASE_BYTES + 50_000_000 * per_cell + frames);
        let msg = e.to_string();
        assert!(
            msg.contains(&format!(
                "a fast run of 50000000 cells needs about {} bytes ({per_cell} per cell, {frames} \
                 for ring.html's frames)",
                e.need
            )),
            "{msg}"
        );
        assert!(
            msg.contains("1073741824 bytes of memory available"),
            "{msg}"
        );
        assert!(check_fits(1_000, Mode::Fast, &body, true, Some(1 << 30)).is_ok());
        assert!(check_fits(u64::MAX, Mode::Fast, &body, true, None).is_ok());
        // A fast run stays about 1 kB per cell.
        assert!((500..4_000).contains(&per_cell), "{per_cell}");
        // The frames: 28.8 kB a cell up to a thousand cells, then bounded.
        assert_eq!(animation_bytes(36), 36 * 28_800);
        assert_eq!(animation_bytes(1_000), 28_800_000);
        assert_eq!(animation_bytes(1_000_000), 28_800_000);
        // A million-cell fast run with its outputs fits in 2 GB.
        assert!(check_fits(1_000_000, Mode::Fast, &body, true, Some(2 << 30)).is_ok());
        // A fidelity cell adds its node, about 17.5 kB.
        let fidelity = run_bytes_per_cell(Mode::Fidelity, &body);
        assert!(
            (15_000..25_000).contains(&(fidelity - per_cell)),
            "{fidelity}"
        );
        let e = check_fits(100_000, Mode::Fidelity, &body, false, Some(1 << 30)).unwrap_err();
        assert!(
            e.to_string().contains("a fidelity run of 100000 cells"),
            "{e}"
        );
    }
}
