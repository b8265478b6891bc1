//! Acclaim ASF/AMC motion-capture skeletons and Jacobian inverse kinematics for Bevy.
//!
//! Layers, lowest first; nothing imports upward:
//! - [`acclaim`]: the file format (lexer, ASF and AMC readers, typed errors with lines);
//! - [`kinematics`]: skeleton model, poses, forward kinematics, and [`kinematics::ik`].
//!
//! ```no_run
//! use bevy_acclaim_ik::acclaim::{parse_amc, parse_asf};
//! use bevy_acclaim_ik::kinematics::ik::{Chain, IkSettings, IkSolver, Target};
//! use bevy_acclaim_ik::kinematics::{LoadOptions, Motion, Skeleton};
//!
//! let asf = parse_asf(&std::fs::read("assets/acclaim/cmu/02/02.asf")?)?;
//! let amc = parse_amc(&std::fs::read("assets/acclaim/cmu/02/02_01.amc")?, &asf)?;
//! let options = LoadOptions::default();
//! let skeleton = Skeleton::from_asf(&asf, &options);
//! let mut pose = Motion::from_amc(&amc, &skeleton, &options).frame(0).to_vec();
//! let chain = Chain::from_names(&skeleton, "lowerback", "rfingers")?;
//! let target = Target::at(glam::DVec3::new(-5.0, 20.0, -25.0));
//! let status = IkSolver::new().solve(&skeleton, &chain, &target, &mut pose, &[], &IkSettings::default())?;
//! println!("converged {} after {} iterations, error {}", status.converged, status.iterations, status.error);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![warn(missing_docs)]

pub mod acclaim;
pub mod ecs;
pub mod kinematics;

pub use ecs::{AcclaimIkPlugin, AcclaimIkSet};
