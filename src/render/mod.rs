//! What the `render` feature adds over the plugin: gizmos and bone meshes ([`debug`]), the
//! egui control panel and, with `inspector`, the world inspector ([`ui`]).

pub mod debug;
pub mod ui;
