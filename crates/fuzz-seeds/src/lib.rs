//! The seed writer both fuzz crates' generators (`examples/seeds.rs` in
//! crates/fuzz-cell and crates/fuzz-dynamixel) use: each seed goes to
//! `seeds/<target>/<name>` in the fuzz crate, or, with `--check` on the
//! command line, is compared with the committed file there (CI: the seeds
//! still match their generator).
#![forbid(unsafe_code)]

use std::path::PathBuf;

/// Where the seeds go, and whether they are written or checked.
#[derive(Clone, Debug)]
pub struct Seeds {
    root: PathBuf,
    check: bool,
}

impl Seeds {
    /// The seeds of the fuzz crate at `manifest_dir` (its
    /// `env!("CARGO_MANIFEST_DIR")`), checked if the arguments hold
    /// `--check`, else written.
    pub fn from_args(manifest_dir: &str) -> Self {
        Seeds {
            root: PathBuf::from(manifest_dir).join("seeds"),
            check: std::env::args().any(|a| a == "--check"),
        }
    }

    /// Writes `bytes` as seed `name` of `target` (printing its path and
    /// size), or checks that the committed seed holds exactly them.
    ///
    /// # Panics
    ///
    /// If the seed cannot be written, or (checking) differs from `bytes`:
    /// the generator's way to fail.
    pub fn write(&self, target: &str, name: &str, bytes: &[u8]) {
        let dir = self.root.join(target);
        let path = dir.join(name);
        if self.check {
            let on_disk = std::fs::read(&path).unwrap_or_default();
            assert!(
                on_disk == bytes,
                "{} differs from what examples/seeds.rs writes: run it",
                path.display()
            );
        } else {
            std::fs::create_dir_all(&dir).expect("seed directory");
            std::fs::write(&path, bytes).expect("seed file");
            println!("{} ({} bytes)", path.display(), bytes.len());
        }
    }
}
