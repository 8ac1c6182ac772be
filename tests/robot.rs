//! The shipped robot's URDF, forward kinematics and inverse kinematics.

use bt_builder::robot::{solve_ik, IkOptions, RobotModel};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

fn cafe_bot() -> RobotModel {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/robots/cafe_bot/robot.urdf"
    );
    RobotModel::from_urdf(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn urdf_has_base_torso_head_and_two_six_joint_arms() {
    let m = cafe_bot();
    assert_eq!(m.links[0].name, "base_link");
    for side in ["left", "right"] {
        let chain = m
            .chain(
                m.link("torso_link").unwrap(),
                m.link(&format!("{side}_tool_link")).unwrap(),
            )
            .unwrap();
        assert_eq!(chain.len(), 6, "{side} arm has six actuated joints");
        let g = m.joint(&format!("{side}_gripper_joint")).unwrap();
        let mimic = m.joint(&format!("{side}_gripper_mimic_joint")).unwrap();
        assert_eq!(m.joints[mimic].mimic.map(|x| x.0), Some(g));
    }
    let head = m.chain(0, m.link("head_camera_link").unwrap()).unwrap();
    let names: Vec<&str> = head.iter().map(|&j| m.joints[j].name.as_str()).collect();
    assert_eq!(
        names,
        ["torso_lift_joint", "head_pan_joint", "head_tilt_joint"]
    );
}

#[test]
fn forward_kinematics_follows_joint_motion_and_mimics() {
    let m = cafe_bot();
    let base = Isometry3::translation(1.0, 2.0, 0.0);
    let mut q = m.rest_positions();
    let cam = m.link("head_camera_link").unwrap();
    let p0 = m.link_poses(&base, &q)[cam].translation.vector;
    q[m.joint("torso_lift_joint").unwrap()] = 0.2;
    let p1 = m.link_poses(&base, &q)[cam].translation.vector;
    assert!((p1 - p0 - Vector3::new(0.0, 0.0, 0.2)).norm() < 1e-12);
    // Panning the head by 90 degrees turns the camera's forward axis from +X to +Y.
    q[m.joint("head_pan_joint").unwrap()] = std::f64::consts::FRAC_PI_2;
    let fwd = m.link_poses(&base, &q)[cam].rotation * Vector3::x();
    assert!((fwd - Vector3::y()).norm() < 1e-9, "{fwd}");
    // The mimic finger opens opposite to the driven one.
    let g = m.joint("left_gripper_joint").unwrap();
    q[g] = 0.03;
    let poses = m.link_poses(&base, &q);
    let a = poses[m.link("left_finger_a_link").unwrap()]
        .translation
        .vector;
    let b = poses[m.link("left_finger_b_link").unwrap()]
        .translation
        .vector;
    assert!(
        ((a - b).norm() - 0.08).abs() < 1e-9,
        "fingers 0.02 + 2 * 0.03 apart"
    );
}

#[test]
fn ik_reaches_a_cup_on_a_table_within_limits() {
    let m = cafe_bot();
    let base = Isometry3::identity();
    let tip = m.link("right_tool_link").unwrap();
    let chain = m.chain(m.link("base_link").unwrap(), tip).unwrap();
    assert_eq!(chain.len(), 7, "torso lift plus six arm joints");
    // A side grasp 0.55 m ahead at table height, gripper level and pointing forward.
    let target = Isometry3::from_parts(
        Translation3::new(0.55, -0.2, 0.82),
        UnitQuaternion::identity(),
    );
    let sol = solve_ik(
        &m,
        &base,
        &chain,
        tip,
        &target,
        &m.rest_positions(),
        &IkOptions::default(),
    );
    assert!(sol.converged, "{sol:?}");
    for &j in &chain {
        let (lo, hi) = m.joints[j].limits;
        assert!(sol.q[j] >= lo && sol.q[j] <= hi);
    }
    let reached = m.link_poses(&base, &sol.q)[tip].translation.vector;
    assert!((reached - target.translation.vector).norm() < 0.006);
}

#[test]
fn ik_reports_out_of_reach_instead_of_pretending() {
    let m = cafe_bot();
    let base = Isometry3::identity();
    let tip = m.link("left_tool_link").unwrap();
    let chain = m.chain(0, tip).unwrap();
    let target = Isometry3::translation(2.5, 0.0, 0.8);
    let sol = solve_ik(
        &m,
        &base,
        &chain,
        tip,
        &target,
        &m.rest_positions(),
        &IkOptions::default(),
    );
    assert!(!sol.converged);
    assert!(sol.position_error > 1.0);
}

#[test]
fn bad_urdf_is_an_error_not_a_panic() {
    for text in [
        "",
        "<robot name='x'></robot>",
        "<robot name='x'><link name='a'/><link name='b'/></robot>",
        "<robot name='x'><link name='a'><visual><geometry><mesh filename='m.stl'/></geometry></visual></link></robot>",
        "<robot name='x'><link name='a'/><joint name='j' type='revolute'><parent link='a'/><child link='zz'/></joint></robot>",
    ] {
        assert!(RobotModel::from_urdf(text).is_err(), "{text}");
    }
}

#[test]
fn the_left_arm_mirrors_the_right_one_and_reaches_mirrored_targets() {
    // The environment's hand_laterality "left" needs a left arm that reaches what the right one reaches,
    // mirrored in the base's XZ plane.
    let m = cafe_bot();
    let base = Isometry3::identity();
    let root = m.link("base_link").unwrap();
    let mut reached = Vec::new();
    for (side, y) in [("right", -0.2), ("left", 0.2)] {
        let tip = m.link(&format!("{side}_tool_link")).unwrap();
        let chain = m.chain(root, tip).unwrap();
        let target =
            Isometry3::from_parts(Translation3::new(0.55, y, 0.82), UnitQuaternion::identity());
        let sol = solve_ik(
            &m,
            &base,
            &chain,
            tip,
            &target,
            &m.rest_positions(),
            &IkOptions::default(),
        );
        assert!(sol.converged, "{side}: {sol:?}");
        let poses = m.link_poses(&base, &sol.q);
        reached.push(poses[tip].translation.vector);
        // The other arm did not move.
        let other = if side == "left" { "right" } else { "left" };
        for j in m
            .chain(root, m.link(&format!("{other}_tool_link")).unwrap())
            .unwrap()
        {
            if m.joints[j].name != "torso_lift_joint" {
                assert_eq!(sol.q[j], m.rest_positions()[j], "{}", m.joints[j].name);
            }
        }
    }
    let mirrored = Vector3::new(reached[0].x, -reached[0].y, reached[0].z);
    assert!((mirrored - reached[1]).norm() < 0.012, "{reached:?}");
    // At rest the two tools are mirror images too.
    let q = m.rest_positions();
    let poses = m.link_poses(&base, &q);
    let r = poses[m.link("right_tool_link").unwrap()].translation.vector;
    let l = poses[m.link("left_tool_link").unwrap()].translation.vector;
    assert!((Vector3::new(r.x, -r.y, r.z) - l).norm() < 1e-9, "{r} {l}");
}
