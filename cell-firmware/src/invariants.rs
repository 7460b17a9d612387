//! The invariants of the wire decoder and of a [`Cell`] on any input,
//! written once for the fuzz targets (`crates/fuzz-cell`) and the property
//! tests (`tests/`). Feature `invariants`; never in a board image.
//!
//! Each check panics with what broke: that is its job. The runners read a
//! script from arbitrary bytes through [`arbitrary::Unstructured`]
//! (integers little-endian, missing bytes read as zero, byte runs cut
//! short at the end), so every input is a valid script, and random bytes still make CRC-valid frames with
//! wild values, steps a neighbour would send, corrupted copies, reboots,
//! parameter changes and silences.
//!
//! - [`check_decoders`]: `push` byte by byte and `feed` in any chunking
//!   give the same frames and counters; counters match the results; every
//!   frame is finite, re-encodes to itself, and came from bytes whose
//!   sync is within 2 bits and whose payload is intact or within what the
//!   parity repairs (6 bytes of the codeword).
//! - [`check_tick`]: the state is finite and in its [`Band`]; the goal is
//!   the state's, in 0..=4095 and within the joint limits; each side's
//!   bytes decode cleanly at a fresh decoder (no error of any kind), in
//!   the band, with the cell's flags, the current frame last.
//! - [`run_cell`]: no receive changes the state, every frame a receive
//!   takes in is in the band, and no cell goes without a step for more
//!   than [`max_stall_ticks`] ticks, whatever it hears.

use arbitrary::{Result, Unstructured};

use crate::angle::command;
use crate::band::Band;
use crate::cell::{Cell, CellConfig, SyncMode, TickOutput, MAX_FRAMES_PER_TICK, UNPLACED_STEP};
use crate::model::Morphogens;
use crate::params::{Params, Preset};
use crate::rng::SplitMix64;
use crate::wire::{
    fec, field, Flags, Frame, FrameDecoder, WireError, WireStats, KNOWN_FLAGS, MAX_WIRE_LEN,
    PAYLOAD_LEN, SYNC_TOLERANCE,
};
use crate::{joint_angle, JointLimits, Side};

/// A value in [-1, 1] from one byte.
fn unit(u: &mut Unstructured<'_>) -> Result<f32> {
    Ok(f32::from(u.arbitrary::<i8>()?) / 127.0)
}

/// Frames compared by bits, so -0.0 and 0.0 differ.
pub fn same_frame(a: &Frame, b: &Frame) -> bool {
    a.step == b.step && a.flags == b.flags && same_state(&a.state, &b.state)
}

fn same_state(a: &Morphogens, b: &Morphogens) -> bool {
    a.act.to_bits() == b.act.to_bits()
        && a.inh.to_bits() == b.inh.to_bits()
        && a.pas.to_bits() == b.pas.to_bits()
}

/// Most results one decoder gives per chunk that [`check_decoders`] cuts.
const MAX_CHUNK: usize = 96;

/// Feeds `stream` to one decoder byte by byte ([`FrameDecoder::push`]) and
/// to another in chunks ([`FrameDecoder::feed`]) whose lengths `cuts`
/// gives (clamped to 0..=96; the rest in 96-byte chunks when it ends), and
/// checks after every chunk that both gave the same frames and counters.
/// Returns the counters.
pub fn check_decoders(stream: &[u8], cuts: impl IntoIterator<Item = usize>) -> WireStats {
    let mut by_byte = ByteDecoder::default();
    let mut chunked = FrameDecoder::new();
    let mut rest = stream;
    let mut cuts = cuts.into_iter();
    while !rest.is_empty() {
        let n = cuts.next().unwrap_or(MAX_CHUNK).min(MAX_CHUNK);
        let (chunk, tail) = rest.split_at(n.min(rest.len()));
        let mut want = [None; MAX_CHUNK];
        let mut wanted = 0;
        for &b in chunk {
            if let Some(f) = by_byte.push(stream, b) {
                want[wanted] = Some(f);
                wanted += 1;
            }
        }
        let mut got = 0;
        chunked.feed(chunk, |f| {
            let w = want.get(got).copied().flatten();
            assert!(
                w.is_some_and(|w| same_frame(&w, &f)),
                "feed gave {f:?} as frame {got} of a chunk where push gave {w:?}"
            );
            got += 1;
        });
        assert_eq!(got, wanted, "feed and push gave different frame counts");
        assert_eq!(
            chunked.stats(),
            by_byte.d.stats(),
            "feed and push counted apart"
        );
        rest = tail;
    }
    chunked.stats()
}

/// A decoder fed by [`FrameDecoder::push`] with every result checked.
#[derive(Default)]
struct ByteDecoder {
    d: FrameDecoder,
    /// Bytes pushed so far.
    at: usize,
    ok: u32,
    crc: u32,
    version: u32,
    bad: u32,
}

impl ByteDecoder {
    /// Pushes `byte`, the next of `stream`; returns a good frame.
    fn push(&mut self, stream: &[u8], byte: u8) -> Option<Frame> {
        let result = self.d.push(byte);
        self.at += 1;
        if let Some(r) = result {
            // A result completes a candidate: the bytes just pushed.
            assert!(self.at >= MAX_WIRE_LEN, "a result after {} bytes", self.at);
            let window = &stream[self.at - MAX_WIRE_LEN..self.at];
            match r {
                Ok(f) => {
                    self.ok += 1;
                    check_frame(&f, window);
                }
                Err(WireError::Crc) => self.crc += 1,
                Err(WireError::Version(v)) => {
                    assert_ne!(v, crate::wire::VERSION, "version error for our version");
                    self.version += 1;
                }
                Err(WireError::BadValue) => self.bad += 1,
                Err(WireError::Framing) => panic!("push reported a framing error as a result"),
            }
        }
        let s = self.d.stats();
        assert_eq!(
            (s.frames_ok, s.crc_errors, s.version_errors, s.bad_values),
            (self.ok, self.crc, self.version, self.bad),
            "counters do not match the results"
        );
        assert!(s.corrected <= s.frames_ok, "{s:?}");
        // Each candidate holds 36 bytes and a failed one gives up its first.
        let candidates = s.frames_ok + s.copies + s.crc_errors + s.version_errors + s.bad_values;
        let room = self.at.saturating_sub(MAX_WIRE_LEN - 1);
        assert!(
            candidates as usize <= room,
            "{candidates} candidates in {} bytes",
            self.at
        );
        assert!(s.framing_errors as usize <= self.at, "{s:?}");
        result.and_then(Result::ok)
    }
}

/// A frame the decoder accepted from `window`: what validation promises
/// (finite values, only known flags: the payload parses back to itself),
/// and no further from the bytes it came from than the code repairs.
fn check_frame(f: &Frame, window: &[u8]) {
    let s = f.state;
    assert!(
        s.act.is_finite() && s.inh.is_finite() && s.pas.is_finite(),
        "{f:?}"
    );
    let mut payload = [0u8; PAYLOAD_LEN];
    f.emit(&mut payload);
    let back = Frame::parse(&payload);
    assert!(
        back.is_ok_and(|b| same_frame(&b, f)),
        "{f:?} re-parses as {back:?}"
    );
    let wire = f.to_wire();
    let sync_bits: u32 = wire[field::SYNC]
        .iter()
        .zip(&window[field::SYNC])
        .map(|(a, b)| (a ^ b).count_ones())
        .sum();
    let differ = |r: core::ops::Range<usize>| {
        let (a, b) = (&wire[r.clone()], &window[r]);
        a.iter().zip(b).filter(|(a, b)| a != b).count()
    };
    assert!(
        sync_bits <= SYNC_TOLERANCE,
        "{f:?} from a sync {sync_bits} bits off"
    );
    // An intact payload is taken on its CRC, whatever its parity; a
    // repaired one was at most 6 bytes from its codeword.
    let repaired = differ(field::CODEWORD);
    assert!(
        differ(field::PAYLOAD) == 0 || repaired <= fec::MAX_CORRECTABLE,
        "{f:?} from a codeword {repaired} bytes off"
    );
}

/// Builds a byte stream from a script into `out` (as much as fits) and
/// returns it: garbage, encoded frames with any values, corrupted and
/// truncated frames, repeats of the last frame, payloads with reserved
/// flags or another version.
pub fn wire_stream<'b>(u: &mut Unstructured<'_>, out: &'b mut [u8]) -> Result<&'b [u8]> {
    let mut len = 0;
    let mut last = [0u8; MAX_WIRE_LEN];
    while !u.is_empty() && len < out.len() {
        let op = u.arbitrary::<u8>()?;
        // Bits 0-2 pick what comes, bits 3-7 how much of it.
        let bytes: &[u8] = match op & 7 {
            1 | 2 => {
                last = any_frame(u)?.to_wire();
                if op & 7 == 2 {
                    corrupt(u, &mut last, usize::from(op >> 3) % 9)?;
                }
                &last
            }
            3 => &last,
            4 => &last[..usize::from(op >> 3) % MAX_WIRE_LEN],
            5 => {
                last = odd_payload(u)?;
                &last
            }
            _ => u.bytes(usize::from(op >> 3).min(u.len()))?,
        };
        let n = bytes.len().min(out.len() - len);
        out[len..len + n].copy_from_slice(&bytes[..n]);
        len += n;
    }
    Ok(&out[..len])
}

/// A frame with any step, any bits in the morphogens and any known flags.
fn any_frame(u: &mut Unstructured<'_>) -> Result<Frame> {
    let step = u.arbitrary::<u32>()?;
    let state = Morphogens {
        act: u.arbitrary::<f32>()?,
        inh: u.arbitrary::<f32>()?,
        pas: u.arbitrary::<f32>()?,
    };
    Ok(frame(step, state, u.arbitrary()?))
}

fn frame(step: u32, state: Morphogens, flags: u8) -> Frame {
    Frame {
        step,
        state,
        flags: Flags {
            torque_on: flags & 1 != 0,
            just_rebooted: flags & 2 != 0,
        },
    }
}

/// Flips `n` bytes of `wire` where the script says (the sync included).
fn corrupt(u: &mut Unstructured<'_>, wire: &mut [u8; MAX_WIRE_LEN], n: usize) -> Result<()> {
    for _ in 0..n {
        let at = usize::from(u.arbitrary::<u8>()?) % MAX_WIRE_LEN;
        wire[at] ^= u.arbitrary::<u8>()? | 1;
    }
    Ok(())
}

/// A frame whose payload has a valid CRC and parity but reserved flag bits
/// or another version: what a newer or broken sender puts on the wire.
fn odd_payload(u: &mut Unstructured<'_>) -> Result<[u8; MAX_WIRE_LEN]> {
    let frame = any_frame(u)?;
    let (version, flags): (u8, u8) = (u.arbitrary()?, u.arbitrary()?);
    Ok(frame.resealed(|p| {
        p[field::PAYLOAD_VERSION] = version;
        p[field::PAYLOAD_FLAGS] |= flags & !KNOWN_FLAGS;
    }))
}

/// The decoder target: the first byte picks raw bytes or a built stream
/// ([`wire_stream`]), the second seeds the chunk lengths.
pub fn run_decoder(data: &[u8]) -> WireStats {
    let mut u = Unstructured::new(data);
    let stats = decode_script(&mut u);
    // Integers past the end read as zero and byte runs are cut to what is
    // left, so no script runs out.
    stats.unwrap_or_else(|e| panic!("a script that ran out: {e}"))
}

fn decode_script(u: &mut Unstructured<'_>) -> Result<WireStats> {
    let (mode, seed): (u8, u8) = (u.arbitrary()?, u.arbitrary()?);
    let mut rng = SplitMix64::new(u64::from(seed));
    let longest = 1 + u64::from(mode >> 1) % MAX_CHUNK as u64;
    let cuts = core::iter::from_fn(|| Some((rng.next_u64() % (longest + 1)) as usize));
    Ok(if mode & 1 == 0 {
        check_decoders(u.bytes(u.len())?, cuts)
    } else {
        let mut buf = [0u8; 4096];
        check_decoders(wire_stream(u, &mut buf)?, cuts)
    })
}

/// Checks one tick's output of `cell` (and the cell after it).
pub fn check_tick(cell: &Cell, out: &TickOutput) {
    let band = cell.band();
    let state = cell.state();
    assert!(band.contains(&state), "state {state:?} outside {band:?}");
    assert_eq!(out.step, cell.step_number());
    let limits = cell.config().limits;
    let goal = out.command;
    assert_eq!(
        goal,
        command(joint_angle(state), &limits),
        "goal of another state"
    );
    let (lo, hi) = (
        command(limits.min_rad, &limits).ticks,
        command(limits.max_rad, &limits).ticks,
    );
    assert!(
        goal.ticks <= 4095 && (lo..=hi).contains(&goal.ticks),
        "goal {goal:?} outside {limits:?} ({lo}..={hi} ticks)"
    );
    let flags = Flags {
        torque_on: cell.torque_on(),
        just_rebooted: cell.just_rebooted(),
    };
    for (side, buf) in [("left", &out.to_left), ("right", &out.to_right)] {
        let bytes = buf.as_bytes();
        let frames = bytes.len() / MAX_WIRE_LEN;
        assert!(
            bytes.len() % MAX_WIRE_LEN == 0 && (1..=MAX_FRAMES_PER_TICK).contains(&frames),
            "{} bytes to the {side}",
            bytes.len()
        );
        let mut d = FrameDecoder::new();
        let mut sent = [None; MAX_FRAMES_PER_TICK];
        let mut n = 0;
        d.feed(bytes, |f| {
            if let Some(slot) = sent.get_mut(n) {
                *slot = Some(f);
            }
            n += 1;
        });
        let s = d.stats();
        assert!(
            s.rejected() == 0 && s.corrected == 0 && s.frames_ok + s.copies == frames as u32,
            "the {side} neighbour's decoder: {s:?}"
        );
        for f in sent.iter().flatten() {
            assert!(band.contains(&f.state), "sent {f:?}, outside {band:?}");
            assert_eq!(f.flags, flags, "sent {f:?}");
        }
        // The current frame goes last; a catch-up frame before it is older.
        let last = sent[n - 1].unwrap_or_else(|| unreachable!("counted above"));
        let placed = last.step != UNPLACED_STEP || !flags.just_rebooted;
        let step = if placed {
            cell.step_number()
        } else {
            UNPLACED_STEP
        };
        assert!(
            same_frame(&last, &frame_of(step, state, flags)),
            "the {side} neighbour's last frame {last:?}, the cell at {} {state:?}",
            cell.step_number()
        );
        if let (2, Some(first)) = (n, sent[0]) {
            assert!(first.step < cell.step_number(), "catch-up frame {first:?}");
        }
    }
}

fn frame_of(step: u32, state: Morphogens, flags: Flags) -> Frame {
    Frame { step, state, flags }
}

/// Most ticks a cell with this timeout may go without a step, whatever it
/// hears: a rebooted cell waits until each side is heard or timed out
/// (timeout + 2 ticks), then a placed cell mirrors a side that does not
/// help after as many again.
pub fn max_stall_ticks(timeout: u32) -> u32 {
    2 * (timeout + 2)
}

/// A cell configured from the script: any preset, ring size, mode, a short
/// timeout, any seed, noise up to 1, joint limits within +-4 rad, any link
/// room, alpha and v where valid.
pub fn cell_config(u: &mut Unstructured<'_>) -> Result<CellConfig> {
    let preset = Preset::ALL[usize::from(u.arbitrary::<u8>()?) % Preset::ALL.len()];
    let cells = 3 + u32::from(u.arbitrary::<u8>()?) % 251;
    let p = tweak(u, preset.params(cells))?;
    let mut c = CellConfig::new(u32::from(u.arbitrary::<u8>()?), p);
    let flags = u.arbitrary::<u8>()?;
    if flags & 1 != 0 {
        c.mode = SyncMode::FreeRunning;
    }
    c.link_frames_per_tick = (flags >> 1) % 4;
    c.neighbour_timeout_ticks = u32::from(flags >> 3);
    c.seed = u64::from(u.arbitrary::<u32>()?);
    c.noise = f32::from(u.arbitrary::<u8>()?) / 255.0;
    let (a, b) = (4.0 * unit(u)?, 4.0 * unit(u)?);
    c.limits = JointLimits {
        min_rad: a.min(b),
        max_rad: a.max(b),
    };
    Ok(c)
}

/// `p` with the script's alpha and v, if that validates.
fn tweak(u: &mut Unstructured<'_>, p: Params) -> Result<Params> {
    let (how, alpha, v) = (u.arbitrary::<u8>()?, u.arbitrary::<u8>()?, unit(u)?);
    let q = Params {
        alpha: if how & 1 != 0 {
            f32::from(alpha) / 255.0
        } else {
            p.alpha
        },
        v: if how & 2 != 0 { 30.0 * v } else { p.v },
        ..p
    };
    Ok(if q.validate().is_ok() { q } else { p })
}

/// A neighbour's frame for `cell`: a step near its own, far or unplaced,
/// and a state near its own, across its band and past it, or any bits.
fn frame_for(u: &mut Unstructured<'_>, cell: &Cell) -> Result<Frame> {
    let how = u.arbitrary::<u8>()?;
    let own = cell.step_number();
    let step = match how % 4 {
        0 | 1 => own.wrapping_add_signed(i32::from(u.arbitrary::<i8>()? % 4)),
        2 => u.arbitrary::<u32>()?,
        _ => UNPLACED_STEP,
    };
    let Band { reaction, pas } = cell.band();
    let s = cell.state();
    let state = match (how >> 2) % 4 {
        0 => Morphogens {
            act: s.act + 0.01 * unit(u)?,
            inh: s.inh + 0.01 * unit(u)?,
            pas: s.pas + 0.01 * unit(u)?,
        },
        1 => s,
        2 => Morphogens {
            act: 1.25 * reaction * unit(u)?,
            inh: 1.25 * reaction * unit(u)?,
            pas: 1.25 * pas * unit(u)?,
        },
        _ => Morphogens {
            act: u.arbitrary::<f32>()?,
            inh: u.arbitrary::<f32>()?,
            pas: u.arbitrary::<f32>()?,
        },
    };
    Ok(frame(step, state, how >> 4))
}

/// What [`run_cell`] did, for tests that want the script to have reached
/// somewhere.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CellRun {
    /// Ticks run.
    pub ticks: u32,
    /// Ticks on which the cell advanced.
    pub advanced: u32,
}

/// The cell target: a cell configured by the script ([`cell_config`]) and
/// fed on both sides, with ticks in between; every tick checked
/// ([`check_tick`]), every receive leaves the state alone, no stall longer
/// than [`max_stall_ticks`]. At the end the cell is left alone until it
/// must have stepped.
pub fn run_cell(data: &[u8]) -> CellRun {
    let mut u = Unstructured::new(data);
    let run = cell_script(&mut u);
    // Integers past the end read as zero and byte runs are cut to what is
    // left, so no script runs out.
    run.unwrap_or_else(|e| panic!("a script that ran out: {e}"))
}

fn cell_script(u: &mut Unstructured<'_>) -> Result<CellRun> {
    let config = cell_config(u)?;
    let Ok(mut cell) = Cell::new(config) else {
        panic!("a preset with valid alpha and v was refused: {config:?}");
    };
    let mut run = Runner {
        stall_limit: max_stall_ticks(config.neighbour_timeout_ticks),
        stalled: 0,
        stats: CellRun::default(),
    };
    while !u.is_empty() {
        let op = u.arbitrary::<u8>()?;
        let side = if op & 8 != 0 { Side::Right } else { Side::Left };
        match op % 8 {
            0 => {
                let n = usize::from(u.arbitrary::<u8>()? % 80);
                run.receive(&mut cell, side, u.bytes(n.min(u.len()))?);
            }
            1 | 2 => {
                let mut wire = frame_for(u, &cell)?.to_wire();
                if op % 8 == 2 {
                    corrupt(u, &mut wire, usize::from(op >> 4) % 8)?;
                }
                let cut = usize::from(u.arbitrary::<u8>()?) % (MAX_WIRE_LEN + 1);
                run.receive(&mut cell, side, &wire[..cut]);
                run.receive(&mut cell, side, &wire[cut..]);
            }
            3 => {
                // Its own bytes back, as a cell wired to itself would hear.
                let out = run.tick(&mut cell);
                run.receive(&mut cell, Side::Right, out.to_left.as_bytes());
                run.receive(&mut cell, Side::Left, out.to_right.as_bytes());
            }
            4 => {
                cell.reboot();
                run.stalled = 0;
            }
            5 => cell.set_torque(op & 16 != 0),
            6 => {
                let p = tweak(u, cell.config().params)?;
                assert!(cell.set_params(p).is_ok(), "{p:?} validated");
            }
            _ => {
                for _ in 0..=op >> 4 {
                    run.tick(&mut cell);
                }
            }
        }
    }
    for _ in 0..=run.stall_limit {
        run.tick(&mut cell);
    }
    Ok(run.stats)
}

struct Runner {
    stall_limit: u32,
    stalled: u32,
    stats: CellRun,
}

impl Runner {
    fn receive(&mut self, cell: &mut Cell, side: Side, bytes: &[u8]) {
        let (state, step, heard) = (cell.state(), cell.step_number(), cell.last_heard(side));
        cell.receive(side, bytes);
        assert!(
            same_state(&cell.state(), &state) && cell.step_number() == step,
            "receive changed the state"
        );
        // A frame taken in was checked at the door.
        let now = cell.last_heard(side);
        if let Some(f) = now.filter(|f| heard.is_none_or(|h| !same_frame(&h, f))) {
            assert!(
                cell.band().contains(&f.state),
                "took in {f:?}, outside {:?}",
                cell.band()
            );
        }
    }

    fn tick(&mut self, cell: &mut Cell) -> TickOutput {
        let out = cell.tick();
        check_tick(cell, &out);
        self.stats.ticks += 1;
        if out.advanced {
            self.stats.advanced += 1;
            self.stalled = 0;
        } else {
            self.stalled += 1;
            assert!(
                self.stalled <= self.stall_limit,
                "{} ticks without a step (timeout {})",
                self.stalled,
                cell.config().neighbour_timeout_ticks
            );
        }
        out
    }
}
