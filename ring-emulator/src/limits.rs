//! The bounds every stage shares, kept below `sim` so that the simulated
//! robot, the jobs and the parsers check against the same value.

/// Longest run, robot seconds (about 28 hours). The recorder keeps every
/// metric sample for the figures, about 15 MB of memory per 1,000 s, so a
/// run this long peaks near 1.5 GB; fidelity mode takes about 8 minutes
/// of wall time per 100,000 s.
pub const MAX_SECONDS: f64 = 1e5;
