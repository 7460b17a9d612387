//! Dynamixel Protocol 2.0 (work in progress: see issue 3).
#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
