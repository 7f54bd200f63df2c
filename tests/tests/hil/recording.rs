//! Recording live: a dataset, a route, and a route goal followed to its last node.

use super::*;

#[test]
fn the_recorder_writes_live_rgb_and_odometry_as_a_dataset() {
    let rig = Rig::new("record", 6, "");
    let out_dir = rig.dir.join("dataset");
    // The simulated robot stands at the start and serves its cameras for 2.5 s.
    let mut sim = rig.sim_robot(&["--scenario", "free", "--no-goal", "--time-limit", "2.5"]);
    let rec = Command::new(common::bridge_binary())
        .args(["record", "--config"])
        .arg(&rig.config)
        .arg("--out")
        .arg(&out_dir)
        .args(["--rate", "4", "--duration", "4"])
        .output()
        .unwrap();
    let _ = outcome(&mut sim, Duration::from_secs(20), &rig);
    assert!(
        rec.status.success(),
        "{}",
        String::from_utf8_lossy(&rec.stderr)
    );
    let summary: Value = serde_json::from_slice(&rec.stdout).unwrap();
    let trajectories = summary["trajectories"].as_array().unwrap();
    assert_eq!(trajectories.len(), 1, "{summary:#}");
    let frames = summary["frames"].as_u64().unwrap() as usize;
    assert!(
        (7..=11).contains(&frames),
        "about 2.5 s at 4 Hz: {summary:#}"
    );
    assert!(
        summary["skipped"].as_u64().unwrap() >= 3,
        "the gap after the robot left"
    );
    let name = trajectories[0].as_str().unwrap();
    let traj = out_dir.join(name);
    for i in 0..frames {
        let jpg = std::fs::read(traj.join(format!("{i}.jpg"))).unwrap();
        assert_eq!(&jpg[..2], &[0xff, 0xd8], "frame {i} is a JPEG");
    }
    assert!(!traj.join(format!("{frames}.jpg")).exists());
    // The pickle is the writer's, with the robot's (standing) odometry pose in every row.
    let world = semgeonav_hil::sim::scenario::Scenario::Free
        .world(1000)
        .unwrap();
    let pickle = std::fs::read(traj.join("traj_data.pkl")).unwrap();
    let expected = semgeonav_bridge::dataset::writer::traj_data_pickle(
        &vec![[world.start.x, world.start.y]; frames],
        &vec![world.start.yaw; frames],
    );
    assert_eq!(pickle, expected);
    let names = std::fs::read_to_string(out_dir.join("traj_names.txt")).unwrap();
    assert_eq!(names.trim(), name);
    let config = std::fs::read_to_string(out_dir.join("data_config.yaml")).unwrap();
    assert!(
        config.contains("semgeonav_go2:") && config.contains("metric_waypoint_spacing: 0.1"),
        "{config}"
    );
}

#[test]
fn record_route_writes_a_node_every_half_metre_of_a_live_drive() {
    let rig = Rig::new("record-route", 19, "");
    let route_dir = rig.dir.join("route");
    let mut bridge = Kill(rig.bridge());
    let mut sim = rig.sim_robot(&["--scenario", "free", "--seed", "1000", "--time-limit", "9"]);
    let rec = Command::new(common::bridge_binary())
        .args(["record-route", "--config"])
        .arg(&rig.config)
        .arg("--out")
        .arg(&route_dir)
        .args(["--spacing-m", "0.5", "--duration", "8"])
        .output()
        .unwrap();
    let out = outcome(&mut sim, Duration::from_secs(30), &rig);
    let _ = terminate(&mut bridge.0);
    assert!(
        rec.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&rec.stderr),
        rig.logs()
    );
    let summary: Value = serde_json::from_slice(&rec.stdout).unwrap();
    let route = semgeonav_bridge::route::Route::load(
        &route_dir,
        semgeonav_bridge::image_codec::SizeLimit::new(4096, 4096),
    )
    .unwrap();
    let n = route.nodes.len();
    assert_eq!(summary["nodes"].as_u64(), Some(n as u64), "{summary:#}");
    assert_eq!(route.meta.spacing_m, Some(0.5));
    assert_eq!(route.meta.poses.len(), n);
    // The robot walked most of 8 s at up to 0.4 m/s: a node each 0.5 m, plus the last.
    let walked = out["path_length_m"].as_f64().unwrap();
    assert!(walked > 1.5, "{out:#}");
    let expected = (walked / 0.5).floor() as usize + 1;
    assert!(
        n.abs_diff(expected) <= 2,
        "{n} nodes for {walked:.2} m walked: {summary:#}"
    );
    // Consecutive nodes are about 0.5 m apart along the drive (the last one may be closer).
    for pair in route.meta.poses.windows(2).take(n.saturating_sub(2)) {
        let d = ((pair[1][0] - pair[0][0]).powi(2) + (pair[1][1] - pair[0][1]).powi(2)).sqrt();
        assert!(
            (0.45..=0.65).contains(&d),
            "{d:.3} m between nodes: {:?}",
            route.meta.poses
        );
    }
}

#[test]
fn a_route_goal_is_followed_from_the_route_root_to_its_last_node() {
    // The route the operator picks: recorded in simulation in the same world.
    let routes = std::env::temp_dir().join(format!("semgeonav-hil-routes-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&routes);
    record_route(&routes.join("free-1000"));
    let nodes = semgeonav_bridge::route::Route::load(
        &routes.join("free-1000"),
        semgeonav_bridge::image_codec::SizeLimit::new(4096, 4096),
    )
    .unwrap()
    .nodes
    .len() as i64;
    let rig = Rig::new("route-goal", 22, &format!("route_root = {routes:?}\n"));
    let mut bridge = Kill(rig.bridge());
    let mut sim = rig.sim_robot(&[
        "--scenario",
        "free",
        "--seed",
        "1000",
        "--time-limit",
        "60",
        "--goal-route",
        "free-1000",
    ]);
    let out = outcome(&mut sim, Duration::from_secs(90), &rig);
    let _ = terminate(&mut bridge.0);
    let _ = std::fs::remove_dir_all(&routes);
    let logs = rig.logs();
    // The bridge loaded the route the goal named and reported where it was on it.
    assert_eq!(out["route_name"], "free-1000", "{out:#}\n{logs}");
    assert_eq!(out["route_nodes"].as_i64(), Some(nodes), "{out:#}");
    let trace: Vec<i64> = serde_json::from_value(out["route_closest"].clone()).unwrap();
    eprintln!("closest nodes: {trace:?} of {nodes}");
    assert!(
        trace.last().is_some_and(|&c| c >= nodes - 2),
        "localized near the end: {trace:?} of {nodes}\n{logs}"
    );
    // ... and declared the destination reached with its own model, as the goal-image run
    // does.
    assert!(out["declared_s"].is_number(), "{out:#}\n{logs}");
    assert_eq!(
        out["last_command"],
        serde_json::json!([true, Telemetry::STOP_GOAL_REACHED]),
        "{out:#}"
    );
    assert_eq!(out["collided"], false);
}
