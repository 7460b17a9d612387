//! `serve-bus` and `drive` over real pseudo-terminals (issue 7).
//!
//! Robot time runs 10x faster than wall time on both sides
//! (`--time-scale 10`), so 30 s of robot time take about 3 s. Reply margins
//! are generous (100 ms) for a loaded 2-core machine; nothing here asserts
//! a speed.

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use cell_firmware::Preset;
use hal_dynamixel::clock::StdClock;
use hal_dynamixel::instruction::BulkReadEntry;
use hal_dynamixel::serial::SerialTransport;
use hal_dynamixel::table::{addr, regs, XM430_W210};
use hal_dynamixel::{Bus, BusConfig, BusError};
use ring_emulator::hardware::drive::experiment_schedule;
use ring_emulator::hardware::serve_bus::power_on_ticks;
use ring_emulator::hardware::{drive, Change, DriveConfig, ServeBus, ServeConfig, Step};
use ring_emulator::jobs::experiment::Kind;
use ring_emulator::jobs::Stop;
use ring_emulator::output::trace::read_trace;

const SCALE: f64 = 10.0;

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("loopy-hw-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn serve(split: bool, out: Option<PathBuf>) -> ServeBus {
    let mut c = ServeConfig::new(36);
    c.split = split;
    c.time_scale = SCALE;
    c.out = out;
    ServeBus::start(c).expect("serve-bus starts")
}

fn drive_cfg(ports: &[String], seconds: f64, out: Option<PathBuf>) -> DriveConfig {
    let mut c = DriveConfig::new(
        ports.to_vec(),
        Preset::Calibrated3Lobes.params(36),
        "calibrated-3-lobes",
    );
    c.seconds = seconds;
    c.time_scale = SCALE;
    c.prerun_s = 300.0;
    c.margin_us = 100_000;
    c.out = out;
    c
}

/// Largest joint-angle difference between a drive row and the nearest
/// serve-bus row (any time).
fn nearest_row_distance(row: &[f64], rows: &[Vec<f64>]) -> f64 {
    rows.iter()
        .map(|r| {
            r.iter()
                .zip(row)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn drive_forms_the_pattern_on_the_served_robot_and_its_trace_matches() {
    let sdir = tmp("serve");
    let ddir = tmp("drive");
    let server = serve(false, Some(sdir.clone()));
    let ports = server.paths().to_vec();
    let stop = Stop::default();
    let o = drive(&drive_cfg(&ports, 30.0, Some(ddir.clone())), &stop).expect("drive runs");
    let report = server.stop().expect("serve-bus stops");
    let h = &o.stats;
    assert_eq!(h.ids_per_port, vec![(0..36).collect::<Vec<u8>>()]);
    assert!(h.cycles > 20, "{h:?}");
    assert!(h.cycles_with_missing * 5 <= h.cycles, "{h:?}");
    assert_eq!(h.read_mode, "fast");
    assert!((o.summary.seconds - 30.0).abs() < 1e-9);
    assert_eq!(o.summary.lobes, 3, "{:?}", o.summary);
    assert!(o.summary.omega_mc < 0.0, "{:?}", o.summary);
    assert!(report.robot_seconds > 30.0, "{report:?}");

    // Every present position drive logged is a state the served body was in.
    let dt = read_trace(ddir.join("trace.csv")).unwrap();
    let st = read_trace(sdir.join("trace.csv")).unwrap();
    assert!(
        dt.len() > 20 && st.len() > dt.len(),
        "{} {}",
        dt.len(),
        st.len()
    );
    let half_tick = std::f64::consts::TAU / 4096.0 / 2.0;
    for (k, row) in dt.thetas.iter().enumerate().step_by(5) {
        let d = nearest_row_distance(row, &st.thetas);
        assert!(
            d <= half_tick + 1e-9,
            "drive row {k} at t = {}: {d}",
            dt.t[k]
        );
    }
    // And the robot really took the pattern's shape: joint angles spread
    // well beyond the circle's 2 pi / 36.
    let last = dt.thetas.last().unwrap();
    let spread = last.iter().cloned().fold(f64::MIN, f64::max)
        - last.iter().cloned().fold(f64::MAX, f64::min);
    assert!(spread > 0.3, "{last:?}");
    for f in ["summary.json", "trace.csv", "hardware.json", "ring.html"] {
        assert!(ddir.join(f).exists(), "{f}");
    }
    let _ = std::fs::remove_dir_all(&sdir);
    let _ = std::fs::remove_dir_all(&ddir);
}

#[test]
fn split_robot_works_over_two_ports() {
    let server = serve(true, None);
    let ports = server.paths().to_vec();
    assert_eq!(ports.len(), 2);
    let stop = Stop::default();
    let o = drive(&drive_cfg(&ports, 10.0, None), &stop).expect("drive runs");
    let h = &o.stats;
    assert_eq!(
        h.ids_per_port,
        vec![(0..18).collect::<Vec<u8>>(), (18..36).collect::<Vec<u8>>()]
    );
    assert!(h.cycles_with_missing * 5 <= h.cycles, "{h:?}");
    // The goals reached both halves: every servo is torqued and moved off the circle.
    let circle = power_on_ticks(36);
    let moved = (0..36u8)
        .filter(|&id| {
            server
                .with_device(usize::from(id), |d| {
                    assert!(d.torque_enabled(), "servo {id}");
                    d.present_position() != circle
                })
                .unwrap()
        })
        .count();
    assert!(moved >= 30, "{moved}");
    server.stop().unwrap();
}

/// A ring larger than one bus's IDs: 300 servos on two buses of 150, each
/// with the IDs 0..149, served on two pseudo-terminals and driven over both.
#[test]
fn a_ring_of_300_servos_runs_over_two_buses_each_with_its_own_ids() {
    let n = 300;
    let mut c = ServeConfig::new(n);
    c.cells_per_bus = Some(150);
    c.time_scale = SCALE;
    let server = ServeBus::start(c).expect("serve-bus starts");
    let ports = server.paths().to_vec();
    assert_eq!(ports.len(), 2);
    let mut cfg = drive_cfg(&ports, 5.0, None);
    cfg.params = Preset::Calibrated3Lobes.params(u32::from(n));
    cfg.cells_per_bus = Some(150);
    cfg.fail = vec![7, 160];
    let o = drive(&cfg, &Stop::default()).expect("drive runs");
    let h = &o.stats;
    let ids: Vec<u8> = (0..150).collect();
    assert_eq!(h.ids_per_port, vec![ids.clone(), ids]);
    assert_eq!(h.first_cell_per_port, vec![0, 150]);
    assert!(h.cycles_with_missing * 5 <= h.cycles, "{h:?}");
    assert_eq!(o.summary.cells, u32::from(n));
    // Cell 160 is ID 10 on the second bus: its torque is off; ID 10 on
    // the first bus (cell 10) is driven. Both buses' goals arrived.
    let torque = |cell: usize| server.with_device(cell, |d| d.torque_enabled()).unwrap();
    assert!(!torque(7) && !torque(160));
    assert!(torque(10) && torque(150) && torque(299));
    let circle = power_on_ticks(n);
    let moved = (0..usize::from(n))
        .filter(|&cell| {
            server
                .with_device(cell, |d| d.present_position() != circle)
                .unwrap()
        })
        .count();
    assert!(moved >= 280, "{moved}");
    server.stop().unwrap();
}

#[test]
fn unplugged_for_a_second_drive_counts_errors_and_carries_on() {
    let server = serve(false, None);
    let ports = server.paths().to_vec();
    let stop = Stop::default();
    let mut cfg = drive_cfg(&ports, 40.0, None);
    cfg.margin_us = 20_000;
    let o = std::thread::scope(|s| {
        let h = s.spawn(|| drive(&cfg, &stop));
        // Torque goes on after the scan and setup; then 0.3 s of ramp and
        // 4 s of run: unplug half a second into the run.
        let t0 = Instant::now();
        while !server.with_device(0, |d| d.torque_enabled()).unwrap() {
            assert!(
                t0.elapsed() < Duration::from_secs(60),
                "drive never started"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        std::thread::sleep(Duration::from_millis(800));
        server.unplug_for(Duration::from_secs(1));
        h.join().unwrap()
    })
    .expect("drive survives the unplugged second");
    let h = &o.stats;
    assert!(h.errors.timeouts > 0, "{h:?}");
    assert!(h.cycles_all_missing > 0, "{h:?}");
    assert!(h.cycles_with_missing < h.cycles, "{h:?}");
    assert_eq!(o.summary.servo_bus.timeouts, h.errors.timeouts);
    assert_eq!(o.summary.mode, "robot");
    assert!((o.summary.seconds - 40.0).abs() < 1e-9);
    // Reads came back after the cable was "plugged in" again.
    // (Without that, every cycle after the first 20 % of the run would miss.)
    assert!(h.cycles_with_missing * 2 < h.cycles, "{h:?}");
    assert!(o.samples.last().unwrap().t > 35.0);
    server.stop().unwrap();
}

type PtyBus = Bus<SerialTransport, StdClock>;

fn client(path: &str, baud: u32) -> PtyBus {
    let port = SerialTransport::open(path, baud).expect("open the pseudo-terminal");
    Bus::new(
        port,
        StdClock::new(),
        BusConfig {
            margin_us: 100_000,
            ..BusConfig::with_baud(baud)
        },
    )
}

#[test]
fn standard_protocol_operations_work_at_any_baud_setting() {
    let mut c = ServeConfig::new(36);
    c.return_delay_us = Some(100);
    let server = ServeBus::start(c).unwrap();
    let path = server.paths()[0].clone();
    for baud in [57_600, 1_000_000, 4_000_000] {
        let mut bus = client(&path, baud);
        let p = bus.ping(7).unwrap();
        assert_eq!(p.model_number, XM430_W210.model_number);
        assert_eq!(bus.get(7, regs::TORQUE_ENABLE).unwrap(), 0);
        assert_eq!(bus.get(7, regs::RETURN_DELAY_TIME).unwrap(), 50);
        assert_eq!(
            bus.get(3, regs::PRESENT_POSITION).unwrap(),
            power_on_ticks(36)
        );
    }
    let mut bus = client(&path, 4_000_000);
    bus.config_mut().return_delay_us = 100;
    // Broadcast ping finds all 36.
    let mut found = [hal_dynamixel::PingInfo {
        id: 0,
        model_number: 0,
        firmware: 0,
    }; 64];
    assert_eq!(bus.scan(&mut found).unwrap(), 36);
    // No servo 40.
    assert_eq!(bus.ping(40).unwrap_err(), BusError::Timeout);
    // Write, sync write, bulk write.
    bus.set(1, regs::PROFILE_VELOCITY, 0).unwrap();
    bus.sync_write(regs::LED, &[(2u8, 1u8), (3, 1)]).unwrap();
    bus.bulk_write(&[
        (4, addr::LED, &[1u8][..]),
        (5, addr::PROFILE_VELOCITY, &[9, 0, 0, 0][..]),
    ])
    .unwrap();
    assert_eq!(bus.get(3, regs::LED).unwrap(), 1);
    assert_eq!(bus.get(5, regs::PROFILE_VELOCITY).unwrap(), 9);
    // Sync read, fast sync read, bulk read.
    let ids: Vec<u8> = (0..36).collect();
    let mut out = vec![Ok(0i32); 36];
    assert_eq!(
        bus.sync_read(regs::PRESENT_POSITION, &ids, &mut out)
            .unwrap(),
        36
    );
    assert_eq!(
        bus.fast_sync_read(regs::PRESENT_POSITION, &ids, &mut out)
            .unwrap(),
        36
    );
    assert!(out.iter().all(|r| *r == Ok(power_on_ticks(36))));
    let entries = [
        BulkReadEntry {
            id: 2,
            address: addr::LED,
            length: 1,
        },
        BulkReadEntry {
            id: 6,
            address: addr::PRESENT_POSITION,
            length: 4,
        },
    ];
    let mut data = [0u8; 5];
    let mut res = [Ok(()); 2];
    assert_eq!(bus.bulk_read_raw(&entries, &mut data, &mut res).unwrap(), 2);
    assert_eq!(data[0], 1);
    // Torque on and a goal: the joint moves through the body mechanics.
    bus.set(1, regs::TORQUE_ENABLE, 1).unwrap();
    bus.set(1, regs::GOAL_POSITION, 2048 + 400).unwrap();
    let t0 = Instant::now();
    let mut moved = false;
    while t0.elapsed() < Duration::from_secs(10) {
        let p = bus.get(1, regs::PRESENT_POSITION).unwrap();
        if p > power_on_ticks(36) + 100 {
            moved = true;
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(moved);
    // A new ID (EEPROM, torque off): the same joint answers under it.
    bus.set(8, regs::ID, 100).unwrap();
    assert_eq!(bus.ping(8).unwrap_err(), BusError::Timeout);
    assert_eq!(
        bus.get(100, regs::PRESENT_POSITION).unwrap(),
        power_on_ticks(36)
    );
    bus.set(100, regs::ID, 8).unwrap();
    // Reboot: torque off again.
    bus.reboot(1).unwrap();
    std::thread::sleep(Duration::from_millis(50));
    assert_eq!(bus.get(1, regs::TORQUE_ENABLE).unwrap(), 0);
    // The return delay is honoured: a ping never comes back sooner.
    let t = Instant::now();
    bus.ping(9).unwrap();
    assert!(t.elapsed() >= Duration::from_micros(100));
    server.stop().unwrap();
}

#[test]
fn the_loopy_binary_serves_and_drives() {
    let bin = env!("CARGO_BIN_EXE_loopy");
    let mut sb = Command::new(bin)
        .args(["serve-bus", "--time-scale", "10", "--wall-seconds", "60"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(sb.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let path = line.trim().to_string();
    assert!(path.starts_with("/dev/"), "{path:?}");
    let out = tmp("bin");
    let r = Command::new(bin)
        .args([
            "drive",
            "--port",
            &path,
            "--seconds",
            "5",
            "--time-scale",
            "10",
        ])
        .args([
            "--prerun",
            "300",
            "--margin-us",
            "100000",
            "--fail",
            "4,5",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let _ = sb.kill();
    let _ = sb.wait();
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(
        r.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&r.stderr)
    );
    assert!(stdout.contains("36 servos"), "{stdout}");
    let hw: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("hardware.json")).unwrap()).unwrap();
    assert_eq!(hw["failed_servos"], serde_json::json!([4, 5]));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn scheduled_steps_change_parameters_and_fail_servos_live() {
    let server = serve(false, None);
    let ports = server.paths().to_vec();
    let mut cfg = drive_cfg(&ports, 12.0, None);
    cfg.schedule = vec![
        Step::parse("4:v=2").unwrap(),
        Step::parse("6:fail=3,4").unwrap(),
    ];
    let stop = Stop::default();
    let o = drive(&cfg, &stop).expect("drive runs");
    let h = &o.stats;
    assert_eq!(h.applied_steps.len(), 2, "{h:?}");
    assert!((h.applied_steps[0].0 - 4.0).abs() < 0.01, "{h:?}");
    assert_eq!(h.failed_servos, vec![3, 4]);
    assert_eq!(o.summary.params["v"], 2.0);
    for id in 0..36usize {
        let on = server.with_device(id, |d| d.torque_enabled()).unwrap();
        assert_eq!(on, !(3..=4).contains(&id), "servo {id}");
    }
    server.stop().unwrap();
}

#[test]
fn steps_and_experiment_schedules_parse() {
    assert_eq!(
        Step::parse("300:beta=225").unwrap(),
        Step {
            at_s: 300.0,
            change: Change::Param("beta".into(), 225.0)
        }
    );
    assert_eq!(
        Step::parse("1:fail=0,7").unwrap().change,
        Change::TorqueOff(vec![0, 7])
    );
    assert!(Step::parse("x:v=1").is_err());
    assert!(Step::parse("10:dt=1")
        .unwrap_err()
        .to_string()
        .contains("a step sets one of"));
    assert!(Step::parse("10").is_err());
    let (s, total) = experiment_schedule(Kind::WaveSpeed, 36, 300.0, 300.0);
    assert_eq!(s.len(), 5);
    assert_eq!(s[0].at_s, 300.0);
    assert_eq!(s[4].change, Change::Param("v".into(), 2.0));
    assert_eq!(total, 1800.0);
    let (f, total) = experiment_schedule(Kind::Failure, 36, 0.0, 300.0);
    assert_eq!(f.len(), 36);
    assert_eq!(f[0].at_s, 300.0);
    assert_eq!(f[0].change, Change::TorqueOff(vec![0]));
    assert_eq!(total, 37.0 * 300.0);
}

#[test]
fn servos_without_fast_read_are_read_with_sync_read() {
    let mut c = ServeConfig::new(36);
    c.time_scale = SCALE;
    c.no_fast_read = true;
    let server = ServeBus::start(c).unwrap();
    let ports = server.paths().to_vec();
    let mut cfg = drive_cfg(&ports, 5.0, None);
    cfg.margin_us = 20_000;
    let stop = Stop::default();
    let o = drive(&cfg, &stop).expect("drive runs");
    let h = &o.stats;
    assert!(h.fast_read_fallback, "{h:?}");
    assert_eq!(h.read_mode, "sync");
    assert!(h.cycles_with_missing * 5 <= h.cycles, "{h:?}");
    server.stop().unwrap();
}

#[test]
fn ctrl_c_stops_the_binary_safely_and_writes_the_results() {
    let server = serve(false, None);
    let path = server.paths()[0].clone();
    let out = tmp("ctrlc");
    let child = Command::new(env!("CARGO_BIN_EXE_loopy"))
        .args([
            "drive",
            "--port",
            &path,
            "--seconds",
            "600",
            "--time-scale",
            "10",
        ])
        .args(["--margin-us", "100000", "--on-stop", "torque-off", "--out"])
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the torque is on (the run has started), then Ctrl-C.
    let t0 = Instant::now();
    while !server.with_device(0, |d| d.torque_enabled()).unwrap() {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "drive never started"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(1500));
    let st = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let r = child.wait_with_output().unwrap();
    assert!(
        r.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&r.stdout),
        String::from_utf8_lossy(&r.stderr)
    );
    let hw: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("hardware.json")).unwrap()).unwrap();
    assert_eq!(hw["interrupted"], serde_json::json!(true));
    assert!(hw.get("torque_off_unconfirmed").is_none(), "{hw}");
    assert!(hw["robot_s"].as_f64().unwrap() < 600.0);
    assert!(out.join("summary.json").exists());
    let partial = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .any(|e| e.file_name().to_string_lossy().ends_with(".partial"));
    assert!(!partial, "a .partial file was left");
    for id in 0..36usize {
        assert!(
            !server.with_device(id, |d| d.torque_enabled()).unwrap(),
            "{id}"
        );
    }
    server.stop().unwrap();
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_late_reply_is_not_taken_for_the_next_cycles_reply() {
    // 500 us return delay: no honest read of a fast reply takes less.
    let server = serve(false, None);
    let ports = server.paths().to_vec();
    // The margin stays generous for a loaded machine; the stall below is
    // longer still.
    let cfg = drive_cfg(&ports, 20.0, None);
    let stop = Stop::default();
    let o = std::thread::scope(|s| {
        let h = s.spawn(|| drive(&cfg, &stop));
        let t0 = Instant::now();
        while !server.with_device(0, |d| d.torque_enabled()).unwrap() {
            if h.is_finished() {
                return h.join().unwrap();
            }
            assert!(
                t0.elapsed() < Duration::from_secs(60),
                "drive never started"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        std::thread::sleep(Duration::from_millis(400));
        // Longer than the 100 ms margin: that read times out, its reply
        // comes late.
        server.stall_next_reply(Duration::from_millis(300));
        h.join().unwrap()
    })
    .expect("drive runs");
    let h = &o.stats;
    assert!(h.errors.timeouts > 0, "{h:?}");
    // Had the late reply been taken for the next read, every later read
    // would find its reply already waiting (one cycle old) and take far
    // less than the return delay.
    assert!(h.cycle_ms_p50 >= 0.45, "{h:?}");
    server.stop().unwrap();
}

#[test]
fn serve_bus_answers_the_next_packet_within_a_packet_timeout_of_a_truncated_one() {
    use embedded_io::Write as _;
    let server = serve(false, None);
    let mut bus = client(&server.paths()[0], 57_600);
    bus.config_mut().margin_us = 20_000;
    bus.ping(3).expect("servo 3 answers");
    // A header claiming LEN = 1017 (a 1024-byte packet), then silence.
    bus.port_mut()
        .write_all(&[0xFF, 0xFF, 0xFD, 0x00, 0x03, 0xF9, 0x03, 0x02])
        .unwrap();
    let t0 = Instant::now();
    let mut lost = 0;
    while bus.ping(3).is_err() {
        lost += 1;
        assert!(
            t0.elapsed() < Duration::from_secs(5),
            "never answered again"
        );
    }
    let took = t0.elapsed();
    // The servos are at Baud Rate 1 (57600): 178 ms of wire time + 2 ms.
    let timeout = Duration::from_micros(hal_dynamixel::decoder::packet_timeout_us(1024, 57_600));
    assert!(
        lost >= 1,
        "the ping inside the timeout is taken as packet bytes"
    );
    // One timeout, plus one unanswered ping's wait, plus slack for a loaded
    // machine.
    assert!(
        took < timeout + Duration::from_millis(150),
        "{took:?} after the truncated packet"
    );
    let report = server.stop().unwrap();
    assert_eq!(report.rx.timed_out, 1, "{:?}", report.rx);
}

#[test]
fn a_servo_alert_mid_run_is_shown_rebooted_and_not_counted_as_a_bus_error() {
    use hal_dynamixel::HardwareErrors;
    let server = serve(false, None);
    let ports = server.paths().to_vec();
    let cfg = drive_cfg(&ports, 30.0, None);
    let stop = Stop::default();
    let o = std::thread::scope(|s| {
        let h = s.spawn(|| drive(&cfg, &stop));
        let t0 = Instant::now();
        while !server.with_device(7, |d| d.torque_enabled()).unwrap() {
            assert!(
                t0.elapsed() < Duration::from_secs(60),
                "drive never started"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        std::thread::sleep(Duration::from_millis(800));
        assert!(server.raise_alert(7, HardwareErrors::OVERLOAD));
        assert!(!server.with_device(7, |d| d.torque_enabled()).unwrap());
        h.join().unwrap()
    })
    .expect("drive runs through the alert");
    let h = &o.stats;
    let a = h.servo_alerts.get(&7).expect("servo 7's alert counted");
    assert_eq!(a.last_errors, vec!["overload".to_string()]);
    assert!(
        a.alerts >= 1 && a.reboots >= 1 && a.recoveries >= 1,
        "{a:?}"
    );
    assert_eq!(h.servo_alerts.len(), 1, "{:?}", h.servo_alerts);
    assert_eq!(o.summary.servo_alerts, h.servo_alerts);
    // Not filed under bus errors: servo 7 missed no reading.
    assert_eq!(h.errors_per_id.get(&7), None, "{h:?}");
    // Recovered: torque back on (drive holds at the stop), error cleared.
    server
        .with_device(7, |d| {
            assert!(d.torque_enabled() && d.hardware_errors().is_empty());
            assert_eq!(d.status_return_level(), 2);
        })
        .unwrap();
    server.stop().unwrap();
}
