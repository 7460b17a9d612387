//! The root package of the Loopy workspace.
//!
//! It holds no code of its own: its `tests/` folder holds the system tests
//! that cross crate boundaries (locality, emulated ring against a
//! centralized reference, end-to-end runs).
#![forbid(unsafe_code)]
