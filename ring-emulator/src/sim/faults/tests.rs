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
    assert!(err("reboot:1@-1").contains("at least 0"));
    assert!(err("reboot:1@nan").contains("finite"));
    assert!(err("silent:1@1").contains("give its duration"));
    assert!(err("silent:1@1+0").contains("above 0"));
    assert!(err("reboot:1@1+2").contains("drop the +DURATION"));
    let f: Fault = "cut:36@1+1".parse().unwrap();
    assert_eq!(
        f.check(36, 10.0).unwrap_err().to_string(),
        "fault cut:36@1+1: link 36 is not in the ring (links 0 to 35)"
    );
    let f: Fault = "reboot:3@11".parse().unwrap();
    assert!(f
        .check(36, 10.0)
        .unwrap_err()
        .to_string()
        .contains("after the run ends at 10 s"));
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
