//! The hard level: what every solution must meet whatever the tasks ask.
//! The free-flyer rows of the dynamics (1), the contact condition (2) per
//! sole in contact, unilateral corner forces (3) in a linearised friction
//! pyramid, torque limits, and joint position and speed limits as
//! acceleration bounds. [`HardConstraints`] fills them in place and recovers
//! τ from a solution.

mod hard;

pub use hard::{HardConstraints, HardSettings, HardSettingsError, TorqueRecovery, CORNERS, HARD_EQUALITY_ROWS, SOLES};
