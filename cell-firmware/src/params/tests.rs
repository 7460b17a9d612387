use super::*;

#[test]
fn presets_validate_and_round_trip_names() {
    for &p in Preset::ALL {
        assert_eq!(p.name().parse(), Ok(p));
        p.params(36).validate().unwrap();
        assert!(!p.description().is_empty());
    }
    assert!("nope".parse::<Preset>().is_err());
}

#[test]
fn paper_preset_is_verbatim() {
    let p = Preset::Paper.params(36);
    assert_eq!(
        (p.gamma_inh, p.gamma_act, p.beta, p.alpha, p.v, p.s, p.dt),
        (100.0, 1.0, 225.0, 0.001, 1.0, 1.0, 5e-4)
    );
}

#[test]
fn max_dt_matches_inhibitor_bound() {
    // 2 / (225 + 2 * 500 / 0.75) = 2 / 1558.33 = 1.2834e-3
    let p = Preset::Calibrated.params(36);
    assert!((p.max_stable_dt() - 2.0 / (225.0 + 1000.0 / 0.75)).abs() < 1e-9);
}

#[test]
fn validation_errors() {
    let ok = Params {
        s: 1.0,
        ..Preset::Calibrated.params(36)
    };
    let out = |p: Params| match p.validate() {
        Err(ParamError::OutOfRange { key, value, .. }) => (key, value),
        e => panic!("{e:?}"),
    };
    let mut p = ok;
    p.alpha = f32::NAN;
    assert_eq!(out(p).0, "alpha");
    let mut p = ok;
    p.gamma_pas = -1.0;
    assert_eq!(out(p), ("gamma_pas", -1.0));
    let mut p = ok;
    p.s = 0.0;
    assert_eq!(out(p), ("s", 0.0));
    let mut p = ok;
    p.dt = 0.0;
    assert_eq!(out(p), ("dt", 0.0));
    let mut p = ok;
    p.cells = 2;
    assert_eq!(out(p), ("cells", 2.0));
    let mut p = ok;
    p.dt = 2e-3;
    let err = p.validate().unwrap_err();
    match err {
        ParamError::DtTooLarge { max_dt, bound, .. } => {
            assert_eq!(bound, StabilityBound::Inhibitor);
            assert!((max_dt - 2.0 / 1225.0).abs() < 1e-9);
        }
        e => panic!("wrong error {e:?}"),
    }
    let msg = err.to_string();
    assert!(msg.contains("dt <= 2 / (beta + 2 gamma_inh / s)"), "{msg}");
    assert!(msg.contains("largest dt allowed is 0.0016"), "{msg}");
    // Transport bound: gamma_act * s / v^2 = 0.01 / 4 = 2.5e-3 < inhibitor bound
    let mut p = ok;
    p.gamma_inh = 1.0;
    p.beta = 1.0;
    p.gamma_act = 0.01;
    p.v = 2.0;
    p.dt = 3e-3;
    assert!(matches!(
        p.validate(),
        Err(ParamError::DtTooLarge {
            bound: StabilityBound::Transport,
            ..
        })
    ));
}

/// Each bound: its edge passes (or not, when open), just outside fails.
#[test]
fn every_limit_holds_at_its_edges() {
    let base = Preset::Calibrated3Lobes.params(36);
    let with = |key: &str, v: f32| {
        let mut p = base;
        match key {
            "cells" => p.cells = v as u32,
            _ => p.set(key, v).unwrap(),
        }
        p.validate()
    };
    let rejected = |key: &str, v: f32| match with(key, v) {
        Err(ParamError::OutOfRange { key: k, value, .. }) => k == key && value == v,
        _ => false,
    };
    for key in ["gamma_act", "gamma_inh", "beta", "s"] {
        assert!(rejected(key, 0.0), "{key} = 0");
        assert!(rejected(key, -1.0), "{key} = -1");
    }
    assert!(with("gamma_pas", 0.0).is_ok());
    assert!(rejected("gamma_pas", -1e-3));
    assert!(with("alpha", 0.0).is_ok());
    assert!(with("alpha", ALPHA_MAX).is_ok());
    assert!(rejected("alpha", 1.01));
    assert!(rejected("alpha", 1e30));
    assert!(rejected("alpha", -1e-3));
    // v = +-100 needs a gamma_act that keeps the transport bound.
    let mut p = base;
    p.gamma_act = 20.0;
    p.dt = 1e-5;
    for v in [-V_MAX, V_MAX] {
        p.v = v;
        assert_eq!(p.validate(), Ok(()), "v = {v}");
    }
    p.v = 100.5;
    assert!(matches!(
        p.validate(),
        Err(ParamError::OutOfRange { key: "v", .. })
    ));
    assert!(with("dt", DT_MIN).is_ok());
    assert!(rejected("dt", 9e-7));
    assert!(with("cells", 3.0).is_ok());
    assert!(with("cells", 253.0).is_ok());
    assert!(with("cells", 1_000_000.0).is_ok());
    assert!(with("cells", CELLS_MAX as f32 - 1.0).is_ok());
    assert!(rejected("cells", 2.0));
    // 2^24 + 1 rounds to 2^24 in f32: still outside.
    let mut p = base;
    assert!(p.set("cells", 16_777_217.0).is_err());
    assert!(p.set("cells", 1e10).is_err());
}

#[test]
fn limits_follow_the_keys() {
    for (l, k) in Params::LIMITS.iter().zip(Params::KEYS) {
        assert_eq!(l.key, k);
        assert!(!l.why().is_empty());
    }
    assert_eq!(Params::limit("beta").unwrap().bound, Bound::<f32>::POSITIVE);
    assert!(Params::limit("nope").is_none());
}

#[test]
fn display_messages() {
    let mut p = Preset::Calibrated.params(36);
    p.beta = -1.0;
    let msg = p.validate().unwrap_err().to_string();
    assert!(
        msg.starts_with("beta must be a finite number > 0, got -1 ("),
        "{msg}"
    );
    p = Preset::Calibrated.params(36);
    p.alpha = 1e30;
    let msg = p.validate().unwrap_err().to_string();
    assert!(
        msg.starts_with("alpha must be a number from 0 to 1, got 1e30 ("),
        "{msg}"
    );
    p.alpha = f32::NAN;
    assert!(p.validate().unwrap_err().to_string().contains("got NaN"));
    p = Preset::Calibrated.params(2);
    let msg = p.validate().unwrap_err().to_string();
    assert!(
        msg.starts_with("cells must be a whole number from 3 to 16777215, got 2 ("),
        "{msg}"
    );
    p = Preset::Calibrated.params(36);
    p.gamma_pas = -1.0;
    let msg = p.validate().unwrap_err().to_string();
    assert!(
        msg.starts_with("gamma_pas must be a finite number >= 0, got -1"),
        "{msg}"
    );
    p = Preset::Calibrated.params(36);
    p.v = 101.0;
    let msg = p.validate().unwrap_err().to_string();
    assert!(
        msg.starts_with("v must be a number from -100 to 100, got 101"),
        "{msg}"
    );
    p = Preset::Calibrated.params(36);
    p.dt = 1e-7;
    let msg = p.validate().unwrap_err().to_string();
    assert!(
        msg.starts_with("dt must be a finite number >= 1e-6, got 1e-7"),
        "{msg}"
    );
}

#[test]
fn set_by_name() {
    let mut p = Preset::Paper.params(36);
    p.set("gamma_inh", 500.0).unwrap();
    p.set("s", 0.75).unwrap();
    p.set("dt", 1e-3).unwrap();
    assert_eq!(p, Preset::Calibrated.params(36));
    p.set("cells", 12.0).unwrap();
    assert_eq!(p.cells, 12);
    for bad in [2.5, 2.0, 16_777_216.0, 1e10, -5.0, f32::NAN] {
        assert!(
            matches!(
                p.set("cells", bad),
                Err(ParamError::OutOfRange { key: "cells", .. })
            ),
            "{bad}"
        );
    }
    assert_eq!(p.cells, 12);
    assert!(matches!(
        p.set("beta", f32::INFINITY),
        Err(ParamError::OutOfRange { key: "beta", .. })
    ));
    let err = p.set("gamma_foo", 1.0).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("unknown parameter 'gamma_foo'"), "{msg}");
    assert!(msg.contains("gamma_act"), "{msg}");
    for key in Params::KEYS {
        assert!(p.get(key).is_some());
    }
    // A long non-ASCII key is cut on a char boundary.
    let long = "é".repeat(40);
    match p.set(&long, 1.0) {
        Err(ParamError::UnknownKey(k)) => assert_eq!(k.as_str(), "é".repeat(12)),
        e => panic!("{e:?}"),
    }
}

/// Every entry of the table reaches the key list, the bounds, `get`, `set`,
/// the help texts and the paper preset.
#[test]
fn each_entry_reaches_every_derived_place() {
    assert_eq!(Params::KEYS.len(), Params::LIMITS.len());
    let paper = Preset::Paper.params(36);
    assert_eq!(paper, Params::PAPER);
    for (i, key) in Params::KEYS.into_iter().enumerate() {
        let limit = Params::limit(key).unwrap();
        assert_eq!(limit, &Params::LIMITS[i]);
        assert!(!limit.why().is_empty() && !limit.unit().is_empty(), "{key}");
        let value = paper.get(key).unwrap();
        assert!(limit.bound.contains(value), "{key} = {value}");
        // A value inside the bound, other than the paper's, reaches the field.
        let other = if limit.bound.contains(value + 1.0) {
            value + 1.0
        } else {
            limit.bound.min
        };
        let mut p = paper;
        p.set(key, other).unwrap();
        assert_eq!(p.get(key), Some(other), "{key}");
        assert_ne!(p, paper, "{key}");
        // Outside the bound: the message names the key and the entry's why.
        let bad = limit.bound.min - 1.0;
        let msg = limit.check(bad).unwrap_err().to_string();
        assert!(msg.starts_with(&format!("{key} must be ")), "{msg}");
        assert!(msg.ends_with(&format!("({})", limit.why())), "{msg}");
    }
    assert_eq!(CELLS_LIMIT, *Params::limit("cells").unwrap());
    assert_eq!(Params::limit("cells").unwrap().unit(), "cells");
}

/// The README's "Bounds" table lists every parameter once, in table order,
/// with the unit and bound of its entry.
#[test]
fn readme_lists_every_parameter() {
    let readme = include_str!("../../README.md");
    let table = readme
        .split("| parameter | unit | bound | why |")
        .nth(1)
        .expect("the README has the Bounds table");
    let rows: Vec<Vec<&str>> = table
        .lines()
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .map(|l| l.split('|').map(str::trim).skip(1).take(3).collect())
        .collect();
    let keys: Vec<&str> = rows.iter().map(|r| r[0]).collect();
    assert_eq!(keys, Params::KEYS, "README Bounds rows");
    for (row, limit) in rows.iter().zip(&Params::LIMITS) {
        assert_eq!(row[1], limit.unit(), "unit of {}", limit.key);
        assert_eq!(row[2], limit.bound.to_string(), "bound of {}", limit.key);
    }
}
