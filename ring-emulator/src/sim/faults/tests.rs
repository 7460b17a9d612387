use super::*;

#[test]
fn every_kind_parses_and_prints_back() {
    for text in [
        "reboot:5@100",
        "silent:3@10+2",
        "cut:35@50+2.5",
        "dead:0@0",
        "poison:7@12.25",
        "servo-silent:4@3+1",
        "servo-alert:9@30",
    ] {
        let f: Fault = text.parse().unwrap();
        assert_eq!(f.to_string(), text);
    }
    let f: Fault = " cut : 3 @ 50 + 2 ".parse().unwrap();
    assert_eq!(
        f,
        Fault {
            kind: FaultKind::Cut,
            target: 3,
            at_s: 50.0,
            duration_s: 2.0
        }
    );
}

#[test]
fn bad_faults_name_what_is_wrong() {
    let err = |t: &str| t.parse::<Fault>().unwrap_err().to_string();
    assert!(err("reboot5@1").contains("KIND:TARGET@SECONDS"));
    assert!(err("explode:5@1").contains("unknown fault kind \"explode\""));
    assert!(err("reboot:-1@1").contains("not a cell or link number"));
    assert_eq!(
        err("reboot:1@-1"),
        "fault time \"-1\" must be a number from 0 to 100000 (seconds)"
    );
    assert!(err("reboot:1@nan").contains("from 0 to 100000"));
    assert!(err("silent:1@1").contains("give its duration"));
    assert!(err("silent:1@1+0").contains("> 0 and <= 100000"));
    assert_eq!(
        err("silent:1@1+1e17"),
        "fault duration \"1e17\" must be a number > 0 and <= 100000 (seconds)"
    );
    assert!(err("reboot:1@1+2").contains("drop the +DURATION"));
    // 10 s at dt = 1 ms: ticks 0 to 9999.
    let run = RunTicks {
        ticks: 10_000,
        tick_ns: 1_000_000,
    };
    let f: Fault = "cut:36@1+1".parse().unwrap();
    assert_eq!(
        f.check(36, &run).unwrap_err().to_string(),
        "fault cut:36@1+1: link 36 is not in the ring (links 0 to 35)"
    );
    let last = "reboot:3@9.999".parse::<Fault>().unwrap();
    assert_eq!(last.check(36, &run).unwrap(), 9999);
    for late in ["reboot:3@10", "reboot:3@9.9995", "silent:3@11+1"] {
        let f: Fault = late.parse().unwrap();
        assert_eq!(
            f.check(36, &run).unwrap_err().to_string(),
            format!("fault {late} starts after the run ends: its time must be a number from 0 to 9.999, the run's last tick starting at 9.999 s")
        );
    }
}

#[test]
fn a_schedule_holds_at_most_max_faults() {
    let run = RunTicks {
        ticks: 10_000,
        tick_ns: 1_000_000,
    };
    let fault: Fault = "poison:1@1".parse().unwrap();
    let full = FaultSchedule::new(vec![fault; MAX_FAULTS]);
    assert_eq!(full.check(36, &run).unwrap().len(), MAX_FAULTS);
    let over = FaultSchedule::new(vec![fault; MAX_FAULTS + 1]);
    assert_eq!(
        over.check(36, &run).unwrap_err().to_string(),
        "too many faults (at least 10001): the number of faults must be a whole number from 0 to 10000"
    );
    let text = "poison:1@1\n".repeat(MAX_FAULTS + 1);
    let e = FaultSchedule::parse_lines("f.txt", &text).unwrap_err();
    let e = crate::chain::Chain(&e).to_string();
    assert!(e.starts_with("f.txt:10001: too many faults"), "{e}");
}

#[test]
fn a_schedule_file_has_comments_and_names_its_bad_line() {
    let text =
        "# reboot three neighbours\nreboot:4@10\nreboot:5@10  # and one more\n\nreboot:6@10\n";
    let faults = FaultSchedule::parse_lines("f.txt", text).unwrap();
    assert_eq!(faults.len(), 3);
    let e = FaultSchedule::parse_lines("f.txt", "reboot:1@1\nnope\n").unwrap_err();
    let e = crate::chain::Chain(&e).to_string();
    assert!(e.starts_with("f.txt:2: fault \"nope\""), "{e}");
    let sorted = FaultSchedule::new(vec![
        "reboot:1@5".parse().unwrap(),
        "reboot:2@1".parse().unwrap(),
    ]);
    assert_eq!(sorted.faults()[0].target, 2);
}
