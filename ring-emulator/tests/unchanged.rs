//! What a user sees must not change when the house is rearranged: the
//! figures of two reference runs (recorded before the ring-emulator
//! redesign) and the flags of every subcommand.

use std::path::PathBuf;
use std::process::Command;

use ring_emulator::output::Summary;

fn loopy() -> Command {
    Command::new(env!("CARGO_BIN_EXE_loopy"))
}

fn run(tag: &str, args: &[&str]) -> Summary {
    let out: PathBuf =
        std::env::temp_dir().join(format!("loopy-same-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = loopy()
        .arg("run")
        .args(args)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = Summary::read(out.join("summary.json")).unwrap();
    let _ = std::fs::remove_dir_all(&out);
    s
}

/// omega_mc, omega_me, omega_ce, turning distance, lobes.
fn figures(s: &Summary) -> ([f64; 4], u32) {
    (
        [s.omega_mc, s.omega_me, s.omega_ce, s.turning_distance],
        s.lobes,
    )
}

fn assert_close(got: [f64; 4], want: [f64; 4]) {
    for (g, w) in got.iter().zip(want) {
        assert!((g - w).abs() <= 1e-9, "{got:?} against {want:?}");
    }
}

#[test]
fn the_default_fast_run_gives_the_recorded_figures() {
    let s = run("default", &["--mode", "fast"]);
    let (f, lobes) = figures(&s);
    assert_close(
        f,
        [
            -0.2220777100526539,
            -0.21346765886140862,
            0.008610282608584595,
            0.36108629010577353,
        ],
    );
    assert_eq!(lobes, 3);
}

#[test]
fn the_coulomb_torque_limited_run_with_failures_gives_the_recorded_figures() {
    let s = run(
        "coulomb",
        &[
            "--mode",
            "fast",
            "--friction",
            "coulomb",
            "--servo",
            "torque-limited",
            "--seconds",
            "300",
            "--fail",
            "0,5,9",
        ],
    );
    let (f, lobes) = figures(&s);
    assert_close(
        f,
        [
            -0.06201679824930795,
            -0.06355268290518454,
            0.0016982735000115679,
            0.26057880838435094,
        ],
    );
    assert_eq!(lobes, 2);
}

/// The long flags `loopy SUBCOMMAND --help` lists.
fn flags(sub: &str) -> Vec<String> {
    let o = loopy().args([sub, "--help"]).output().unwrap();
    assert!(o.status.success());
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .filter_map(|l| {
            let l = l.trim_start();
            let l = l.strip_prefix("-h, ").unwrap_or(l);
            let l = if l.len() > 4 && l.as_bytes()[0] == b'-' && l.as_bytes()[2] == b',' {
                &l[4..]
            } else {
                l
            };
            let f = l.strip_prefix("--")?;
            let name: String = f
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '-')
                .collect();
            Some(format!("--{name}"))
        })
        .collect()
}

#[test]
fn every_subcommand_keeps_its_flags() {
    let want: [(&str, &str); 9] = [
        (
            "run",
            "--cells --preset --param --seconds --seed --mode --friction --servo --world --sync --fail \
             --bit-flip-rate --drop-rate --out --trace-every --max-output-mb --qemu-cells \
             --firmware --help",
        ),
        ("bench", "--json --seconds --help"),
        ("dispersion", "--cells --preset --param --help"),
        ("presets", "--help"),
        (
            "serve-bus",
            "--cells --split --cells-per-bus --return-delay-us --time-scale --wall-seconds --unplug-at \
             --unplug-for --servo --friction --no-fast-read --out --trace-every --max-output-mb \
             --help",
        ),
        (
            "drive",
            "--port --cells-per-bus --baud --cells --preset --param --seconds --prerun --noise --seed --fail \
             --step --experiment --step-seconds --warmup --ramp --cycle-ms --profile-velocity \
             --joint-limit --on-stop --read --margin-us --retries --time-scale --out --trace-every \
             --max-output-mb --help",
        ),
        (
            "experiment",
            "--cells --preset --param --step-seconds --warmup-seconds --path-max-seconds \
             --values --order --seed --mode --friction --servo --out --max-output-mb --help",
        ),
        (
            "morphospace",
            "--cells --preset --param --betas --gamma-acts --seconds --seed --shard --jobs \
             --out --help",
        ),
        ("merge", "--out --help"),
    ];
    for (sub, list) in want {
        let mut got = flags(sub);
        let mut want: Vec<String> = list.split_whitespace().map(String::from).collect();
        got.sort();
        want.sort();
        // Flags may be added; none may go.
        for f in &want {
            assert!(got.contains(f), "loopy {sub} lost {f}: {got:?}");
        }
    }
}
