//! Writes the seed corpora in seeds/<target>/: the real mocap fixtures of
//! ring-emulator/tests/fixtures/mocap, the hostile files of the issue and
//! good files of the same generator (`recording::invariants`), a goals
//! file, a body file and a fault schedule. Each seed is run through its
//! target's checks first, and a recording seed must be accepted or refused
//! as it was written to be.
//!
//! cargo run --no-default-features --example seeds              (writes them)
//! cargo run --no-default-features --example seeds -- --check   (CI: they match this file)

use std::path::{Path, PathBuf};

use fuzz_seeds::Seeds;
use ring_emulator::body::BodyFile;
use ring_emulator::output::GoalsWriter;
use ring_emulator::recording::{detect, invariants, Format, ReadOptions};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

fn target_of(format: Format) -> &'static str {
    match format {
        Format::TraceCsv => "trace",
        Format::ViconCsv => "vicon",
        Format::C3d => "c3d",
    }
}

/// Every seed: (target, file name, bytes, whether a recording must be accepted).
fn seeds() -> Vec<(&'static str, String, Vec<u8>, Option<bool>)> {
    let mut out = Vec::new();
    let mocap = root().join("../../ring-emulator/tests/fixtures/mocap");
    for name in [
        "trace.csv",
        "vicon_zup.csv",
        "vicon_yup.csv",
        "c3d_zup.c3d",
        "c3d_yup.c3d",
    ] {
        let bytes = std::fs::read(mocap.join(name)).expect("the mocap fixtures");
        let format = detect(&bytes).expect("a fixture of a known format");
        out.push((
            target_of(format),
            format!("fixture-{name}"),
            bytes,
            Some(true),
        ));
    }
    for (name, bytes) in invariants::accepted() {
        let format = detect(&bytes).expect("a generated file of a known format");
        out.push((target_of(format), format!("good-{name}"), bytes, Some(true)));
    }
    for (name, bytes, _) in invariants::crafted() {
        let format = detect(&bytes).expect("a crafted file of a known format");
        out.push((
            target_of(format),
            format!("crafted-{name}"),
            bytes,
            Some(false),
        ));
    }
    let mut goals = GoalsWriter::new(Vec::new(), 3).expect("in memory");
    for k in 0..20 {
        let t = 0.01 * f64::from(k + 1);
        let g = [0.1 * t.sin(), -0.2, 0.3 * t];
        goals
            .push(t, &g, &[true, k % 5 != 0, true])
            .expect("in memory");
    }
    out.push((
        "goals",
        "goals.csv".into(),
        goals.finish().expect("in memory"),
        None,
    ));
    let body = BodyFile::new(36, &Default::default()).to_json_pretty();
    out.push(("body", "body.json".into(), body.into_bytes(), None));
    let faults = "# a reboot, a cut link, a silent cell\nreboot:1@1\ncut:3@2+1\nsilent:2@1+0.5\n";
    out.push((
        "faults",
        "faults.txt".into(),
        faults.as_bytes().to_vec(),
        None,
    ));
    out
}

fn main() {
    let out = Seeds::from_args(env!("CARGO_MANIFEST_DIR"));
    for (target, name, bytes, accepted) in seeds() {
        if let Some(accepted) = accepted {
            let format = detect(&bytes).expect("a known format");
            let opts = ReadOptions {
                format: Some(format),
                ..ReadOptions::default()
            };
            let got =
                fuzz_recording::with_file(&name, &bytes, |p| invariants::check_file(p, &opts))
                    .unwrap_or_else(|broken| panic!("seed {target}/{name}: {broken}"));
            assert_eq!(got.is_some(), accepted, "seed {target}/{name}");
        }
        out.write(target, &name, &bytes);
    }
}
