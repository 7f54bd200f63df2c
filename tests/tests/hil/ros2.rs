//! A robot driven over ROS 2 topics.

use super::*;

/// A rig whose bridge takes depth, colour and odometry from ROS 2 topics and drives the robot
/// with ROS 2 twists, on loopback, domain `domain` (the simulated robot runs with `--ros2`).
fn ros2_rig(name: &str, port_offset: u16, domain: u16) -> Rig {
    Rig::new(
        name,
        port_offset,
        &format!(
            "[robot]\nlink = \"ros2\"\n\
             [inputs]\ndepth = \"ros2\"\nrgb = \"ros2\"\nstate = \"ros2\"\n\
             [ros2]\ndomain_id = {domain}\nnetworks = [\"lo\"]\n"
        ),
    )
}

#[test]
fn ros2_the_bridge_drives_the_robot_over_ros2_topics_and_drops_malformed_images() {
    let rig = ros2_rig("ros2-goal", 23, 87);
    let mut bridge = Kill(rig.bridge());
    let mut sim = rig.sim_robot(&[
        "--ros2",
        "--scenario",
        "free",
        "--seed",
        "1000",
        "--time-limit",
        "60",
        "--inject-malformed-at",
        "3",
    ]);
    let out = outcome(&mut sim, Duration::from_secs(90), &rig);
    let logs = rig.logs();
    // Only ROS 2 carried the sensors and the commands (the goal image stays on LCM).
    assert_declared_at_the_goal(&out, &logs);
    eprintln!(
        "over ROS 2: declared at {:.2} s (in the tolerance from {:.2} s), success {}, {:.2} m \
         from the goal, min clearance {:.3} m",
        out["declared_s"].as_f64().unwrap(),
        out["reached_s"].as_f64().unwrap(),
        out["success"],
        out["final_goal_distance_m"].as_f64().unwrap(),
        out["min_clearance_m"].as_f64().unwrap()
    );
    assert_bounded_at_speed(&out);
    // Malformed ROS 2 messages: counted per stream, never planned on, and the robot kept
    // driving.
    assert_eq!(out["malformed_sent"], 5, "{out:#}");
    let count = |name: &str| malformed_count(&out, name);
    let malformed = &out["telemetry_malformed"];
    assert_eq!(count("depth"), 2, "{malformed}\n{logs}");
    assert_eq!(count("rgb"), 2, "{malformed}\n{logs}");
    assert_eq!(count("state"), 1, "{malformed}\n{logs}");
    assert_eq!(out["moving_after_malformed"], true, "{out:#}");
    assert!(logs.contains("ROS 2 inputs started"), "{logs}");
    let status = terminate(&mut bridge.0).expect("bridge did not exit on SIGTERM");
    assert!(status.success(), "{status:?}\n{}", rig.logs());
}
