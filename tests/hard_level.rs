//! The hard level's rows: a fill that follows a change of the contact set
//! leaves exactly what a fill into a fresh level leaves (the fill clears the
//! level only when the contact set changes, and must leave no stale entry).

use stepstack::constraints::{HardConstraints, HardSettings, HARD_EQUALITY_ROWS};
use stepstack::hqp::Level;
use stepstack::robot::RobotData;
use stepstack::sim::Data;

mod common;

#[test]
fn a_fill_after_a_contact_change_equals_a_fresh_fill() {
    let robot = common::hrp2();
    let mut data = Data::new(&robot.model).unwrap();
    data.reset_to_keyframe(robot.nominal_key).unwrap();
    let qpos = data.qpos().to_vec();
    let nv = robot.model.nv();
    // Some velocity, so that every kind of row holds nonzero values.
    let qvel: Vec<f64> = (0..nv).map(|i| 0.02 * (i as f64 - 10.0)).collect();
    let mut model = RobotData::new(&robot).unwrap();
    model.update(&qpos, &qvel).unwrap();

    let n = HardConstraints::variable_count(nv);
    let level_for = || Level::new("hard", n, HARD_EQUALITY_ROWS, HardConstraints::inequality_rows(&robot));
    let mut hard = HardConstraints::new(&robot, HardSettings::default());
    hard.update_corners(&robot, &model);
    let mut level = level_for();
    let period = 1e-3;
    for in_contact in [[true, true], [false, true], [true, false], [true, true], [true, true]] {
        hard.fill(&robot, &model, &qpos, period, in_contact, &mut level);
        let mut fresh_hard = HardConstraints::new(&robot, HardSettings::default());
        fresh_hard.update_corners(&robot, &model);
        let mut fresh = level_for();
        fresh_hard.fill(&robot, &model, &qpos, period, in_contact, &mut fresh);
        // Bit for bit: the two fills write the same values in the same places.
        let same = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
        assert!(same(level.equality_matrix.as_slice(), fresh.equality_matrix.as_slice()), "equality rows, contacts {in_contact:?}");
        assert!(same(level.equality_target.as_slice(), fresh.equality_target.as_slice()), "equality targets, contacts {in_contact:?}");
        assert!(same(level.inequality_matrix.as_slice(), fresh.inequality_matrix.as_slice()), "inequality rows, contacts {in_contact:?}");
        assert!(same(level.inequality_lower.as_slice(), fresh.inequality_lower.as_slice()), "lower bounds, contacts {in_contact:?}");
        assert!(same(level.inequality_upper.as_slice(), fresh.inequality_upper.as_slice()), "upper bounds, contacts {in_contact:?}");
    }
    // The check above can fail: a sole in the air has zero-force rows with
    // a 1 in a force column, which a sole in contact must not keep.
    let in_air_row = 6 + 6;
    assert_eq!(level.equality_matrix.row(in_air_row).iter().filter(|&&v| v != 0.0).count(), 0);
    let mut air = level_for();
    hard.fill(&robot, &model, &qpos, period, [false, true], &mut air);
    assert_eq!(air.equality_matrix.row(in_air_row).iter().filter(|&&v| v == 1.0).count(), 1);
}
