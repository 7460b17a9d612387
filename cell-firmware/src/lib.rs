//! The Loopy cell (work in progress: see issue 2).
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
