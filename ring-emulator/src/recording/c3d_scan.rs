//! A checked pre-scan of a C3D file's header and parameter section, before
//! `c3dio` sees it. c3dio trusts every count the file claims: it multiplies
//! a frame count by the bytes per frame (which can wrap) and allocates
//! grids of frames x points before it looks at the data. Here each count
//! (header frame range, POINT:FRAMES, POINT:LONG_FRAMES, the
//! TRIAL:ACTUAL_START_FIELD..ACTUAL_END_FIELD range, POINT:USED, ANALOG:USED,
//! the data start block) is bounded by what the file's size can hold, with
//! bounds-checked reads only. The parameter walk is c3dio's: entries from
//! byte 4 of block 2, each pointing to the next, until a group id of 0.

use super::error::{ErrorKind, Position};

/// Byte 2 of every C3D file.
pub(super) const KEY: u8 = 0x50;
const BLOCK: usize = 512;
/// The largest group id c3dio can add its 8 standard groups after.
const MAX_GROUP_ID: i8 = 119;

/// The file's bytes, read with the parameter block's processor type.
struct Reader<'a> {
    bytes: &'a [u8],
    big_endian: bool,
    dec: bool,
}

fn refuse(at: Position, field: &'static str, found: f64, bound: String) -> ErrorKind {
    ErrorKind::C3dHeader {
        at,
        field,
        found,
        bound,
    }
}

impl Reader<'_> {
    fn get<const N: usize>(&self, at: usize, end: usize) -> Result<[u8; N], ErrorKind> {
        at.checked_add(N)
            .filter(|&e| e <= end)
            .and_then(|e| self.bytes.get(at..e))
            .and_then(|s| <[u8; N]>::try_from(s).ok())
            .ok_or_else(|| {
                refuse(
                    Position::Byte(at as u64),
                    "a parameter entry",
                    at as f64,
                    format!("it must end within the parameter section, before byte {end}"),
                )
            })
    }

    fn u8(&self, at: usize, end: usize) -> Result<u8, ErrorKind> {
        Ok(self.get::<1>(at, end)?[0])
    }

    fn u16(&self, at: usize, end: usize) -> Result<u16, ErrorKind> {
        let b = self.get::<2>(at, end)?;
        Ok(self.word(b))
    }

    fn word(&self, b: [u8; 2]) -> u16 {
        if self.big_endian {
            u16::from_be_bytes(b)
        } else {
            u16::from_le_bytes(b)
        }
    }

    fn float(&self, b: [u8; 4]) -> f32 {
        if self.big_endian {
            f32::from_be_bytes(b)
        } else if self.dec {
            // DEC: words swapped, exponent bias 2 higher (as c3dio reads it).
            let hi = if b[1] == 0 { 0 } else { b[1] - 1 };
            f32::from_le_bytes([b[2], b[3], b[0], hi])
        } else {
            f32::from_le_bytes(b)
        }
    }
}

/// A parameter's type and data as the file stores them.
struct Param<'a> {
    group: String,
    name: String,
    kind: i8,
    data: &'a [u8],
}

impl Param<'_> {
    /// The integers, c3dio's way (an i16 read as u16), or the floats.
    fn numbers(&self, r: &Reader<'_>) -> Vec<f64> {
        match self.kind {
            2 => self
                .data
                .chunks_exact(2)
                .map(|c| f64::from(r.word([c[0], c[1]])))
                .collect(),
            4 => self
                .data
                .chunks_exact(4)
                .map(|c| f64::from(r.float([c[0], c[1], c[2], c[3]])))
                .collect(),
            1 => self.data.iter().map(|&b| f64::from(b)).collect(),
            _ => Vec::new(),
        }
    }
}

/// Checks every count the file claims against its size; returns the frames
/// the header declares.
pub(super) fn scan(bytes: &[u8]) -> Result<usize, ErrorKind> {
    let len = bytes.len();
    let header = |byte: usize, field, found: f64, bound| {
        refuse(Position::Byte(byte as u64), field, found, bound)
    };
    if len < 2 * BLOCK {
        return Err(header(
            len,
            "the file length",
            len as f64,
            format!(
                "the header and the parameter block alone are {} bytes",
                2 * BLOCK
            ),
        ));
    }
    if bytes[1] != KEY {
        return Err(header(
            1,
            "the key byte",
            bytes[1].into(),
            format!("expected {KEY:#x}"),
        ));
    }
    // c3dio reads the parameters from block 2 whatever byte 0 says.
    if bytes[0] != 2 {
        return Err(header(
            0,
            "the parameter block number",
            bytes[0].into(),
            "expected 2 (the block after the header)".into(),
        ));
    }
    let (big_endian, dec) = match bytes[BLOCK + 3] {
        0x54 => (false, false),
        0x55 => (false, true),
        0x56 => (true, false),
        p => {
            return Err(header(
                BLOCK + 3,
                "the processor type",
                p.into(),
                "expected 0x54 (Intel), 0x55 (DEC) or 0x56 (MIPS)".into(),
            ))
        }
    };
    let r = Reader {
        bytes,
        big_endian,
        dec,
    };
    // 1-based 16-bit header word, as the C3D manual numbers them.
    let word = |n: usize| r.word([bytes[2 * n - 2], bytes[2 * n - 1]]);
    let points = usize::from(word(2));
    let analog = usize::from(word(3));
    let (first, last) = (usize::from(word(4)), usize::from(word(5)));
    let scale = r.float([bytes[12], bytes[13], bytes[14], bytes[15]]);
    let data_block = usize::from(word(9));
    let per_channel = usize::from(word(10));

    let blocks = len / BLOCK + 1;
    let data_bound = format!("expected a whole number from 3 to {blocks} (after the parameter block, within the {len} bytes)");
    if !(3..=blocks).contains(&data_block) {
        return Err(header(
            16,
            "the data start block",
            data_block as f64,
            data_bound,
        ));
    }
    let data_at = BLOCK * (data_block - 1);
    let params = walk(&r, BLOCK, data_at)?;
    let find = |group: &str, name: &str| {
        // The last one wins, as in c3dio's map.
        params
            .iter()
            .rfind(|p| p.group.eq_ignore_ascii_case(group) && p.name == name)
    };
    let first_number =
        |group: &str, name: &str| find(group, name).and_then(|p| p.numbers(&r).first().copied());

    if points == 0 {
        return Err(header(
            2,
            "the number of points",
            0.0,
            "expected at least 1 (a recording of markers)".into(),
        ));
    }
    let float = scale <= 0.0;
    let (per_point, per_sample) = if float { (16, 4) } else { (8, 2) };
    let per_frame = points * per_point + analog * per_sample;
    let data_len = len - data_at;
    let capacity = data_len / per_frame;
    let holds = |what: &str| {
        format!(
            "expected {what} from 0 to {capacity} (what the {data_len} data bytes hold at \
             {per_frame} bytes per frame)"
        )
    };
    let param = |name: &'static str, found: f64, bound: String| {
        refuse(Position::Parameter(name), "the value", found, bound)
    };

    if last < first {
        return Err(header(
            8,
            "the last frame",
            last as f64,
            format!("expected at least the first frame {first}"),
        ));
    }
    let header_frames = last - first + 1;
    if header_frames > capacity {
        return Err(header(
            6,
            "the frame range (last - first + 1)",
            header_frames as f64,
            holds("a whole number"),
        ));
    }
    let within = |v: f64| v.is_finite() && v >= 0.0 && v <= capacity as f64;
    for name in ["FRAMES", "LONG_FRAMES"] {
        if let Some(v) = first_number("POINT", name) {
            if !within(v) {
                let full = if name == "FRAMES" {
                    "POINT:FRAMES"
                } else {
                    "POINT:LONG_FRAMES"
                };
                return Err(param(full, v, holds("a frame count")));
            }
        }
    }
    let field = |name: &'static str| -> Result<Option<f64>, ErrorKind> {
        let Some(p) = find("TRIAL", name) else {
            return Ok(None);
        };
        let w = p.numbers(&r);
        let full = if name == "ACTUAL_START_FIELD" {
            "TRIAL:ACTUAL_START_FIELD"
        } else {
            "TRIAL:ACTUAL_END_FIELD"
        };
        match (p.kind, w.as_slice()) {
            // c3dio multiplies the high word by 65535 in 16 bits.
            (2, [_, hi]) if *hi > 1.0 => Err(param(
                full,
                *hi,
                "expected a high word of 0 or 1 (the reader's limit)".into(),
            )),
            (2, [lo, hi]) => Ok(Some(lo + hi * 65535.0)),
            _ => Ok(None),
        }
    };
    if let (Some(start), Some(end)) = (field("ACTUAL_START_FIELD")?, field("ACTUAL_END_FIELD")?) {
        if end < start {
            return Err(param(
                "TRIAL:ACTUAL_END_FIELD",
                end,
                format!("expected at least TRIAL:ACTUAL_START_FIELD {start}"),
            ));
        }
        if !within(end - start + 1.0) {
            return Err(param(
                "TRIAL:ACTUAL_END_FIELD",
                end,
                holds(&format!("a field count (end - {start} + 1)")),
            ));
        }
    }
    if let Some(used) = first_number("POINT", "USED") {
        if used != points as f64 {
            return Err(param(
                "POINT:USED",
                used,
                format!("expected the header's number of points, {points}"),
            ));
        }
    }
    let analog_used = first_number("ANALOG", "USED").unwrap_or(0.0);
    if analog_used * per_channel as f64 != analog as f64 || (analog == 0 && analog_used != 0.0) {
        return Err(param(
            "ANALOG:USED",
            analog_used,
            format!(
                "expected the header's {analog} analog samples per frame over its \
                 {per_channel} samples per channel"
            ),
        ));
    }
    if let Some(start) = first_number("POINT", "DATA_START") {
        if !(3.0..=blocks as f64).contains(&start) {
            return Err(param("POINT:DATA_START", start, data_bound));
        }
    }
    Ok(header_frames)
}

/// Every group and parameter of `bytes[start..end]`, as c3dio walks them.
fn walk<'a>(r: &Reader<'a>, start: usize, end: usize) -> Result<Vec<Param<'a>>, ErrorKind> {
    let mut groups: Vec<(i8, String)> = Vec::new();
    let mut entries: Vec<(i8, String, i8, &'a [u8])> = Vec::new();
    let mut at = start + 4;
    let bad = |at: usize, field: &'static str, found: f64, bound: &str| {
        refuse(Position::Byte(at as u64), field, found, bound.to_string())
    };
    while at + 1 < end {
        let name_len = r.u8(at, end)? as i8;
        let id = r.u8(at + 1, end)? as i8;
        if id == 0 {
            break;
        }
        if name_len == i8::MIN || id == i8::MIN {
            return Err(bad(
                at,
                "a parameter entry's name length or group id",
                -128.0,
                "expected -127 to 127",
            ));
        }
        let name_at = at + 2;
        let n = usize::from(name_len.unsigned_abs());
        let name_end = name_at + n;
        if name_end > end {
            return Err(bad(
                at,
                "a parameter name's length",
                n as f64,
                "past the parameter section",
            ));
        }
        let name: String = r.bytes[name_at..name_end]
            .iter()
            .map(|&b| b as char)
            .collect();
        let offset = usize::from(r.u16(name_end, end)?);
        let next = name_end + offset;
        let mut i = name_end + 2;
        // c3dio numbers up to 8 missing standard groups after the largest
        // id, in an i8.
        if id < -MAX_GROUP_ID {
            return Err(bad(at, "a group id", f64::from(id), "expected -1 to -119"));
        }
        if id < 0 {
            let desc = usize::from(r.u8(i, end)?);
            if i + 1 + desc > end {
                return Err(bad(
                    i,
                    "a group description's length",
                    desc as f64,
                    "past the parameter section",
                ));
            }
            groups.push((id.saturating_abs(), name));
        } else {
            let kind = r.u8(i, end)? as i8;
            if !matches!(kind, -1 | 1 | 2 | 4) {
                return Err(bad(
                    i,
                    "a parameter's data type",
                    kind.into(),
                    "expected -1, 1, 2 or 4",
                ));
            }
            i += 1;
            let dims = usize::from(r.u8(i, end)?);
            i += 1;
            if i + dims > end {
                return Err(bad(
                    i,
                    "a parameter's dimension count",
                    dims as f64,
                    "past the parameter section",
                ));
            }
            let size = r.bytes[i..i + dims]
                .iter()
                .try_fold(usize::from(kind.unsigned_abs()), |n, &d| {
                    n.checked_mul(usize::from(d.max(1)))
                })
                .unwrap_or(usize::MAX);
            i += dims;
            if size >= end || i + size + 1 > end {
                return Err(bad(
                    i,
                    "a parameter's data size",
                    size as f64,
                    "past the parameter section",
                ));
            }
            let data = &r.bytes[i..i + size];
            i += size;
            let desc = usize::from(r.u8(i, end)?);
            if i + 1 + desc > end {
                return Err(bad(
                    i,
                    "a parameter description's length",
                    desc as f64,
                    "past the parameter section",
                ));
            }
            entries.push((id, name.to_ascii_uppercase(), kind, data));
        }
        // As c3dio: an offset of 0 goes on right after the name (always
        // forward, so the walk ends).
        at = next;
    }
    Ok(entries
        .into_iter()
        .map(|(id, name, kind, data)| Param {
            group: groups
                .iter()
                .rfind(|g| g.0 == id)
                .map_or_else(String::new, |g| g.1.clone()),
            name,
            kind,
            data,
        })
        .collect())
}
