//! Nonlinear calibration runs: a ring settles from noisy rest and the lobes
//! (maxima of q_act around the ring) are counted.
//!
//! ```text
//! cargo run --release -p cell-firmware --example calibrate -- \
//!     [time] [seeds] [gamma_inhs] [ss] [noises] [vs] [gamma_acts] [betas] [beta_gamma_acts]
//! ```
//!
//! runs the paper's sweeps on top of `calibrated` (each gamma_act of
//! `gamma_acts` at beta 225, each beta of `betas` at each gamma_act of
//! `beta_gamma_acts`) for every combination of gamma_inh, s, noise size and
//! v. Lists are comma-separated. Defaults: time 200, seeds 5, gamma_inh 500,
//! s 1, noise 0.01, v 0 and 1, gamma_act 0.4,0.9,1.0,1.3, beta
//! 100,300,500 at gamma_act 1.0.
use cell_firmware::dispersion::analyze;
use cell_firmware::model::{count_lobes, step_ring};
use cell_firmware::{CellConfig, Params, Preset};

/// Settles a ring and returns (lobes, activator range, smallest joint angle).
fn settle(p: &Params, time: f32, seed: u64, noise: f32) -> (usize, f32, f32) {
    let n = p.cells as usize;
    let init: Vec<_> = (0..n)
        .map(|c| {
            CellConfig {
                seed,
                noise,
                ..CellConfig::new(c as u32, *p)
            }
            .initial_state()
        })
        .collect();
    let mut a: Vec<f32> = init.iter().map(|m| m.act).collect();
    let mut i: Vec<f32> = init.iter().map(|m| m.inh).collect();
    let mut q: Vec<f32> = init.iter().map(|m| m.pas).collect();
    let (mut a2, mut i2, mut q2) = (a.clone(), i.clone(), q.clone());
    let steps = (time / p.dt) as usize;
    for _ in 0..steps {
        step_ring(&a, &i, &q, &mut a2, &mut i2, &mut q2, p).unwrap();
        std::mem::swap(&mut a, &mut a2);
        std::mem::swap(&mut i, &mut i2);
        std::mem::swap(&mut q, &mut q2);
    }
    let lo = a.iter().cloned().fold(f32::INFINITY, f32::min);
    let hi = a.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
    let theta_min = (0..n).map(|c| a[c] + q[c]).fold(f32::INFINITY, f32::min);
    (count_lobes(&a, 1e-3), hi - lo, theta_min)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let time: f32 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(200.0);
    let seeds: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(5);
    let list = |i: usize, d: &[f32]| -> Vec<f32> {
        args.get(i)
            .map(|s| s.split(',').filter_map(|x| x.parse().ok()).collect())
            .unwrap_or(d.to_vec())
    };
    let gis = list(3, &[500.0]);
    let ss = list(4, &[1.0]);
    let noises = list(5, &[0.01]);
    let vs = list(6, &[0.0, 1.0]);
    let base = Preset::Calibrated.params(36);
    let mut cases: Vec<(f32, f32)> = Vec::new();
    for ga in list(7, &[0.4, 0.9, 1.0, 1.3]) {
        cases.push((ga, 225.0));
    }
    for ga in list(9, &[1.0]) {
        for beta in list(8, &[100.0, 300.0, 500.0]) {
            cases.push((ga, beta));
        }
    }
    println!("time {time}, seeds {seeds}");
    for &gi in &gis {
        for &s in &ss {
            for &noise in &noises {
                for &v in &vs {
                    println!("== gamma_inh {gi} s {s} noise {noise} v {v}");
                    for &(ga, beta) in &cases {
                        let p = Params {
                            gamma_act: ga,
                            beta,
                            gamma_inh: gi,
                            s,
                            v,
                            ..base
                        };
                        let lin = analyze(&p);
                        let mut counts = Vec::new();
                        let mut amp = 0.0;
                        let mut tmin = 0.0;
                        for seed in 0..seeds {
                            let (l, a, t) = settle(&p, time, seed, noise);
                            counts.push(l);
                            amp += a / seeds as f32;
                            tmin += t / seeds as f32;
                        }
                        println!(
                            "gamma_act {ga:4} beta {beta:5}: linear {:?} band {:?} | nonlinear lobes {:?} mean act range {amp:.3} mean min theta {tmin:.3}",
                            lin.lobes, lin.band, counts
                        );
                    }
                }
            }
        }
    }
}
