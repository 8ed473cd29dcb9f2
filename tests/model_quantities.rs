//! The model layer cross-checked against independent computations: J̇v and
//! the CoM Jacobian against finite differences, M v̇ + b against MuJoCo's own
//! inverse dynamics.

mod common;

use nalgebra::{DVector, Vector3};
use stepstack::robot::{Robot, RobotData};
use stepstack::sim::Data;

/// A random state inside the joint limits, floating 2 m above the floor so
/// that no contact or limit constraint is active.
fn random_state(robot: &Robot, rng: &mut common::Lcg) -> (Vec<f64>, Vec<f64>) {
    let mut qpos = robot.nominal_qpos.as_slice().to_vec();
    qpos[0] = rng.range(-0.5, 0.5);
    qpos[1] = rng.range(-0.5, 0.5);
    qpos[2] = 2.0 + rng.range(0.0, 0.5);
    let mut quat = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
    let norm = quat.iter().map(|x| x * x).sum::<f64>().sqrt();
    quat.iter_mut().for_each(|x| *x /= norm);
    qpos[3..7].copy_from_slice(&quat);
    for joint in &robot.joints {
        let (lo, hi) = joint.position_limits;
        qpos[joint.qpos_index] = rng.range(lo + 0.05 * (hi - lo), hi - 0.05 * (hi - lo));
    }
    let qvel = (0..robot.model.nv()).map(|_| rng.range(-1.5, 1.5)).collect();
    (qpos, qvel)
}

#[test]
fn jdot_v_of_every_frame_and_of_the_com_matches_a_central_difference() {
    let robot = common::hrp2();
    let data = Data::new(&robot.model).unwrap();
    let mut at = RobotData::new(&robot).unwrap();
    let mut plus = RobotData::new(&robot).unwrap();
    let mut minus = RobotData::new(&robot).unwrap();
    let mut rng = common::Lcg(7);
    let epsilon = 1e-6;
    for _ in 0..5 {
        let (qpos, qvel) = random_state(&robot, &mut rng);
        let v = DVector::from_column_slice(&qvel);
        let (mut q_plus, mut q_minus) = (qpos.clone(), qpos.clone());
        data.integrate_positions(&mut q_plus, &qvel, epsilon).unwrap();
        data.integrate_positions(&mut q_minus, &qvel, -epsilon).unwrap();
        at.update(&qpos, &qvel).unwrap();
        plus.update(&q_plus, &qvel).unwrap();
        minus.update(&q_minus, &qvel).unwrap();
        for f in 0..at.frames.len() {
            let difference = (&plus.frames[f].jacobian * &v - &minus.frames[f].jacobian * &v) / (2.0 * epsilon);
            let error = (difference - at.frames[f].jdot_v).amax();
            assert!(error < 1e-6, "frame {f}: J̇v differs from the finite difference by {error}");
        }
        let difference = (&plus.com_jacobian * &v - &minus.com_jacobian * &v) / (2.0 * epsilon);
        let error = (difference - at.com_jdot_v).amax();
        assert!(error < 1e-6, "CoM: J̇v differs from the finite difference by {error}");
    }
}

#[test]
fn com_jacobian_matches_a_finite_difference_of_the_com() {
    let robot = common::hrp2();
    let data = Data::new(&robot.model).unwrap();
    let mut at = RobotData::new(&robot).unwrap();
    let mut shifted = RobotData::new(&robot).unwrap();
    let mut rng = common::Lcg(11);
    let nv = robot.model.nv();
    let epsilon = 1e-6;
    for _ in 0..3 {
        let (qpos, qvel) = random_state(&robot, &mut rng);
        at.update(&qpos, &qvel).unwrap();
        for dof in 0..nv {
            let mut direction = vec![0.0; nv];
            direction[dof] = 1.0;
            let mut com = [Vector3::zeros(); 2];
            for (slot, sign) in com.iter_mut().zip([1.0, -1.0]) {
                let mut q = qpos.clone();
                data.integrate_positions(&mut q, &direction, sign * epsilon).unwrap();
                shifted.update(&q, &qvel).unwrap();
                *slot = shifted.com;
            }
            let column = (com[0] - com[1]) / (2.0 * epsilon);
            let error = (column - at.com_jacobian.column(dof)).amax();
            assert!(error < 1e-7, "CoM Jacobian column {dof} off by {error}");
        }
        // The CoM velocity is the Jacobian times v.
        let v = DVector::from_column_slice(&qvel);
        assert!((&at.com_jacobian * &v - at.com_velocity).amax() < 1e-12);
    }
}

/// The CoM Jacobian comes from the free flyer's rows of M; MuJoCo's own
/// subtree Jacobian (a Jacobian per body, mass-weighted) must agree to
/// round-off: 1e-12 m per rad (or per m) of coordinate.
#[test]
fn com_jacobian_matches_mujocos_subtree_jacobian() {
    let robot = common::hrp2();
    let mut data = Data::new(&robot.model).unwrap();
    let mut at = RobotData::new(&robot).unwrap();
    let mut rng = common::Lcg(13);
    let nv = robot.model.nv();
    let mut subtree = vec![0.0; 3 * nv];
    for _ in 0..5 {
        let (qpos, qvel) = random_state(&robot, &mut rng);
        at.update(&qpos, &qvel).unwrap();
        data.qpos_mut().copy_from_slice(&qpos);
        data.qvel_mut().copy_from_slice(&qvel);
        data.forward().unwrap();
        data.jacobian_subtree_com(robot.root, &mut subtree).unwrap();
        for row in 0..3 {
            for column in 0..nv {
                let error = (subtree[row * nv + column] - at.com_jacobian[(row, column)]).abs();
                assert!(error < 1e-12, "CoM Jacobian ({row}, {column}) differs from MuJoCo's by {error}");
            }
        }
    }
}

#[test]
fn mass_matrix_and_bias_match_mujoco_inverse_dynamics() {
    let robot = common::hrp2();
    let mut data = Data::new(&robot.model).unwrap();
    let mut model_data = RobotData::new(&robot).unwrap();
    let mut rng = common::Lcg(3);
    let nv = robot.model.nv();
    for _ in 0..10 {
        let (qpos, qvel) = random_state(&robot, &mut rng);
        let qacc: Vec<f64> = (0..nv).map(|_| rng.range(-5.0, 5.0)).collect();
        data.qpos_mut().copy_from_slice(&qpos);
        data.qvel_mut().copy_from_slice(&qvel);
        data.qacc_mut().copy_from_slice(&qacc);
        data.inverse().unwrap();
        assert_eq!(data.contact_count(), 0, "the state must be free of contacts");
        model_data.update(&qpos, &qvel).unwrap();
        let predicted = &model_data.mass_matrix * DVector::from_column_slice(&qacc) + &model_data.bias;
        let error = (predicted - DVector::from_column_slice(data.qfrc_inverse())).amax();
        assert!(error < 1e-8, "M v̇ + b differs from mj_inverse by {error} N·m");
    }
}
