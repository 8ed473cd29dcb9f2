//! The plant's variants: the measurement channel's latency and noise, and
//! plants from other MJCF files of the same robot.

use std::path::PathBuf;

use stepstack::plant::{MeasurementChannel, MeasurementNoise, PlantError, PlantVariant, Random, Simulation};
use stepstack::sim::Data;

mod common;

fn plant_file(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("mjcf").join("plants").join(name)
}

#[test]
fn a_delayed_channel_delivers_the_state_of_n_ticks_ago() {
    let robot = common::hrp2();
    let mut data = Data::new(&robot.model).unwrap();
    data.reset_to_keyframe(robot.nominal_key).unwrap();
    data.forward().unwrap();
    let mut channel = MeasurementChannel::new(&robot, &data, MeasurementNoise::default(), 3, 0);
    assert_eq!(channel.delay(), 3);
    let mut recorded = Vec::new();
    for tick in 0..10usize {
        data.set_time(tick as f64 * 1e-3);
        data.qpos_mut()[7] = tick as f64 * 0.01;
        channel.record(&data);
        recorded.push((data.time(), data.qpos()[7]));
        let measured = channel.measurement();
        let (time, q) = recorded[tick.saturating_sub(3)];
        assert_eq!((measured.time, measured.qpos[7]), (time, q), "tick {tick}");
    }
}

#[test]
fn noise_has_the_stated_deviation_on_the_joints_and_forces_and_none_on_the_free_flyer() {
    let robot = common::hrp2();
    let mut data = Data::new(&robot.model).unwrap();
    data.reset_to_keyframe(robot.nominal_key).unwrap();
    data.forward().unwrap();
    let noise = MeasurementNoise::STATED;
    let mut channel = MeasurementChannel::new(&robot, &data, noise, 0, 7);
    let joint = robot.joints[3].qpos_index;
    let dof = robot.joints[3].dof_index;
    let (force, _) = robot.soles[0].force_sensor.expect("the robot has sole force sensors");
    let (n, mut sums) = (20_000, [[0.0f64; 2]; 3]);
    for _ in 0..n {
        channel.record(&data);
        let m = channel.measurement();
        assert_eq!(&m.qpos[..7], &data.qpos()[..7], "the free flyer is measured exactly");
        assert_eq!(&m.qvel[..6], &data.qvel()[..6]);
        for (k, error) in [m.qpos[joint] - data.qpos()[joint], m.qvel[dof] - data.qvel()[dof], m.sensordata[force] - data.sensordata()[force]].into_iter().enumerate() {
            sums[k][0] += error;
            sums[k][1] += error * error;
        }
    }
    for (k, sigma) in [noise.joint_position, noise.joint_velocity, noise.force].into_iter().enumerate() {
        let mean = sums[k][0] / n as f64;
        let deviation = (sums[k][1] / n as f64 - mean * mean).sqrt();
        // 20 000 samples: the sample deviation is within 2 % of σ and the
        // mean within 4 σ/√n of zero, far beyond chance.
        assert!((deviation / sigma - 1.0).abs() < 0.02, "channel {k}: deviation {deviation} for σ {sigma}");
        assert!(mean.abs() < 4.0 * sigma / (n as f64).sqrt(), "channel {k}: mean {mean}");
    }
}

#[test]
fn the_generator_is_the_same_for_the_same_seed_and_uniform() {
    let (mut a, mut b, mut c) = (Random::new(3), Random::new(3), Random::new(4));
    let first: Vec<f64> = (0..5).map(|_| a.uniform()).collect();
    assert_eq!(first, (0..5).map(|_| b.uniform()).collect::<Vec<_>>());
    assert_ne!(first, (0..5).map(|_| c.uniform()).collect::<Vec<_>>());
    let mean = (0..100_000).map(|_| a.uniform()).sum::<f64>() / 1e5;
    assert!((mean - 0.5).abs() < 0.005, "mean {mean}");
}

#[test]
fn a_payload_plant_carries_2_kg_more_while_the_controller_keeps_its_own_model() {
    let robot = common::hrp2();
    let variant = PlantVariant { mjcf: Some(plant_file("payload_2kg.xml")), ..PlantVariant::default() };
    let simulation = Simulation::with_variant(&robot, &variant).expect("the shipped plant loads");
    assert!((simulation.robot().mass - 60.0).abs() < 1e-9, "plant mass {}", simulation.robot().mass);
    assert!((robot.mass - 58.0).abs() < 1e-9);
    for (name, factor) in [("mass_plus_10.xml", 1.1), ("mass_minus_10.xml", 0.9), ("mass_plus_20.xml", 1.2), ("mass_minus_20.xml", 0.8), ("sole_friction_0.5.xml", 1.0)] {
        let variant = PlantVariant { mjcf: Some(plant_file(name)), ..PlantVariant::default() };
        let plant = variant.plant_robot(&robot).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!((plant.mass - 58.0 * factor).abs() < 1e-3, "{name}: {} kg", plant.mass);
    }
}

#[test]
fn a_plant_that_is_not_the_same_robot_or_not_there_is_refused_with_its_path() {
    let robot = common::hrp2();
    let missing = PlantVariant { mjcf: Some(PathBuf::from("/nonexistent/plant.xml")), ..PlantVariant::default() };
    let error = missing.plant_robot(&robot).err().expect("refused");
    assert!(error.to_string().contains("/nonexistent/plant.xml"), "{error}");
    // The same robot with its knees' motors swapped: the joint order differs.
    let xml = std::fs::read_to_string(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("mjcf/hrp2_like.xml")).unwrap();
    let right = r#"<motor name="RLEG_JOINT3" joint="RLEG_JOINT3" ctrlrange="-168 168"/>"#;
    let left = r#"<motor name="LLEG_JOINT3" joint="LLEG_JOINT3" ctrlrange="-168 168"/>"#;
    assert!(xml.contains(right) && xml.contains(left), "the knee motors moved in the MJCF: update this test");
    let swapped = xml.replace(right, "@R@").replace(left, right).replace("@R@", left);
    let path = std::env::temp_dir().join(format!("stepstack-swapped-{}.xml", std::process::id()));
    std::fs::write(&path, swapped).unwrap();
    let variant = PlantVariant { mjcf: Some(path.clone()), ..PlantVariant::default() };
    let result = variant.plant_robot(&robot);
    let _ = std::fs::remove_file(&path);
    assert!(matches!(result, Err(PlantError::Incompatible { .. })), "{:?}", result.err());
    let bad_noise = PlantVariant { noise: MeasurementNoise { force: -1.0, ..MeasurementNoise::default() }, ..PlantVariant::default() };
    assert!(matches!(bad_noise.validate(), Err(PlantError::BadNoise(_))));
}
