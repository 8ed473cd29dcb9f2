//! stepstack: whole-body inverse dynamics as a strict-priority hierarchical
//! QP, with a capture-point task and automatic stepping, on MuJoCo.
//!
//! Data flows one way per tick: a [`Measurement`] (joint and base state,
//! sole force sensors) → the model quantities ([`RobotData`]: M, b,
//! Jacobians, J̇v, CoM) → the stepping machine ([`stepping`]: the contact
//! set) → the hard level ([`constraints`]) and the tasks' rows ([`tasks`]) →
//! the strict-priority cascade ([`HierarchicalQp`]) → τ. A [`Controller`]
//! wires one tick; [`plant`] steps a headless MuJoCo simulation around it.
//!
//! ```no_run
//! use std::sync::Arc;
//! use stepstack::{stacks, Controller, Measurement, Robot};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let robot = Arc::new(Robot::from_description_file("mjcf/hrp2_like.toml")?);
//! let mut data = stepstack::sim::Data::new(&robot.model)?;
//! data.reset_to_keyframe(robot.nominal_key)?;
//! data.forward()?;
//! let mut controller = Controller::new(&robot, stacks::standing(), &Measurement::of(&data))?;
//! let mut tau = vec![0.0; robot.model.nu()];
//! for _ in 0..1000 {
//!     data.step1()?;
//!     controller.tick(&Measurement::of(&data), &mut tau)?;
//!     data.ctrl_mut().copy_from_slice(&tau);
//!     data.step2()?;
//! }
//! # Ok(())
//! # }
//! ```
//!
//! The core (everything but [`app`] and [`urdf`]) needs no more than
//! nalgebra, Clarabel, serde and TOML; the app (feature `app`, on by
//! default) adds the command line, logs, plots and video.
//!
//! The crate also builds `libstepstack.so`, a MuJoCo 2.2 control plugin
//! with a C ABI ([`capi`], header `include/stepstack.h`): any MuJoCo host
//! runs the controller from `mjcb_control`, and Debian's `mujoco-simulate`
//! runs it preloaded, with no rebuild.
//!
//! `unsafe` lives in exactly two places: [`sim`], over MuJoCo's C API, and
//! [`capi`], the C ABI that others load. The crate's lint refuses it
//! anywhere else; every unsafe block there says why it is sound.
#![deny(unsafe_code)]
#![deny(unsafe_op_in_unsafe_fn)]

pub mod balance;
#[allow(unsafe_code)]
pub mod capi;
pub mod constraints;
pub mod controller;
pub mod hqp;
pub mod plant;
pub mod robot;
#[allow(unsafe_code)]
pub mod sim;
pub mod stacks;
pub mod stepping;
pub mod tasks;

#[cfg(feature = "app")]
pub mod app;
#[cfg(feature = "urdf")]
pub mod urdf;

pub use controller::{
    BalanceState, Controller, ControllerBuilder, ControllerError, ControllerSettings, LevelSettings, Measurement, TickOutcome,
    TickTimings,
};
pub use hqp::{HierarchicalQp, HqpSettings, HqpStatus, Level};
pub use robot::{Robot, RobotData, RobotDescription, RobotError};
pub use sim::{Data, Model, SimError};
pub use stepping::{StepPhase, SteppingSettings};
pub use tasks::{Task, TaskContext, TaskRows, TaskSettings};
