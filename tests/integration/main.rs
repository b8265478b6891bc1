//! The integration tests, in one binary (each test file of its own would link Bevy again):
//! a module per topic. `tests/alloc.rs` stays apart (its counting allocator sees the whole
//! process), and so does the window test, `tests/screenshot.rs`.
//!
//! Tests that read `../shared` are ignored with a reason ("needs ../shared"); `cargo test -- --include-ignored` runs them.

#[path = "../../examples/common/bench.rs"]
mod bench;
#[path = "../../examples/common/ground_measure.rs"]
mod ground_measure;
#[path = "../../examples/mannequin/mod.rs"]
mod mannequin;
#[path = "../support/random_acclaim.rs"]
mod random_acclaim;
#[path = "../support/random_bvh.rs"]
mod random_bvh;
#[cfg(feature = "gltf")]
#[path = "../support/random_gltf.rs"]
mod random_gltf;
#[path = "../../examples/common/reach_fit.rs"]
mod reach_fit;
#[path = "../../examples/common/reach_measure.rs"]
mod reach_measure;
#[path = "../../examples/common/retarget_measure.rs"]
mod retarget_measure;

mod amc_writer;
mod body;
mod bvh;
mod cone;
mod fk_reference;
#[cfg(feature = "gltf")]
mod gltf_rig;
#[cfg(all(feature = "bevy", feature = "gltf"))]
mod gltf_scene;
mod ground;
mod human_reach;
#[cfg(feature = "bevy")]
mod humanoid_rig;
mod ik;
mod layout;
mod mannequin_files;
mod natural_reach;
mod parse_errors;
mod parse_mutations;
#[cfg(feature = "bevy")]
mod plugin;
mod random_files;
#[cfg(all(feature = "bevy", feature = "gltf"))]
mod retarget;
#[cfg(feature = "gltf")]
mod retarget_files;
#[cfg(feature = "bevy")]
mod rig;
#[cfg(all(feature = "bevy", feature = "gltf"))]
mod second_rig;
mod skeleton_builder;
mod tracker;
