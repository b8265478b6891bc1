//! The character's files: the project's mannequin, or `--asf PATH [--amc PATH] [--scale S]`.
//! Needs no renderer, so the headless crowd uses it too.

#![allow(dead_code)]

use bevy::prelude::*;
use bevy_acclaim_ik::prelude::*;

/// Asset source of files named on the command line: the file system from its root.
pub const USER_SOURCE: &str = "user";
const USER_PREFIX: &str = "user://";

/// Which skeleton and motion a scene loads: the project's mannequin (metres), or
/// `--asf PATH [--amc PATH] [--scale S]`, for example a CMU subject at `--scale 0.0564`.
#[derive(Debug, Clone, Default)]
pub struct CharacterFiles {
    /// Asset path of the `.asf`, if the user named one.
    pub asf: Option<String>,
    /// Asset path of the `.amc`, if the user named one.
    pub amc: Option<String>,
    /// Scale of the user's files (1 for the mannequin, which is in metres).
    pub scale: Option<f64>,
}

/// The mannequin, in metres.
pub const MANNEQUIN: &str = "mannequin/mannequin.asf";

impl CharacterFiles {
    /// Reads one `--asf`, `--amc` or `--scale` value.
    pub fn set(&mut self, flag: &str, value: &str) {
        match flag {
            "--scale" => match value.parse::<f64>() {
                Ok(s) if s.is_finite() && s > 0.0 => self.scale = Some(s),
                _ => eprintln!("--scale needs a positive number, not `{value}`"),
            },
            _ => match std::fs::canonicalize(value) {
                // Files of the user's are read through the `user://` source, rooted at `/`.
                Ok(p) => {
                    let path = format!("{USER_PREFIX}{}", p.to_string_lossy().trim_start_matches('/'));
                    if flag == "--asf" { self.asf = Some(path) } else { self.amc = Some(path) }
                }
                Err(e) => eprintln!("{flag} {value}: {e}"),
            },
        }
    }

    /// Registers [`USER_SOURCE`]; call before `DefaultPlugins`.
    pub fn register_source(app: &mut App) {
        app.register_asset_source(USER_SOURCE, bevy::asset::io::AssetSourceBuilder::platform_default("/", None));
    }

    /// Scale of the skeleton and motion.
    pub fn scale(&self) -> f64 {
        self.scale.unwrap_or(1.0)
    }

    /// Loads the skeleton: the user's `--asf`, else the mannequin.
    pub fn skeleton(&self, assets: &AssetServer) -> Handle<SkeletonAsset> {
        let scale = self.scale();
        assets.load_builder().with_settings(move |s: &mut AsfSettings| s.scale = scale).load(self.asf_path())
    }

    /// Loads the motion: the user's `--amc`, or with the mannequin `default_motion` (a file
    /// under `assets/mannequin/`). A user's `.asf` without `--amc` has none.
    pub fn motion(&self, assets: &AssetServer, default_motion: &str) -> Option<Handle<MotionAsset>> {
        let amc = match (&self.asf, &self.amc) {
            (None, None) => format!("mannequin/{default_motion}"),
            (_, amc) => amc.clone()?,
        };
        let scale = self.scale();
        // A user's motion reads the skeleton named here, wherever the two files are
        // (`/…` is rooted in the `user://` source); the mannequin's `.meta` names its own.
        let skeleton = self.asf.as_ref().map(|_| format!("/{}", self.asf_path().trim_start_matches(USER_PREFIX)));
        Some(
            assets
                .load_builder()
                .with_settings(move |s: &mut AmcSettings| {
                    s.scale = scale;
                    if let Some(skeleton) = &skeleton {
                        s.skeleton.clone_from(skeleton);
                    }
                })
                .load(amc),
        )
    }

    fn asf_path(&self) -> String {
        self.asf.clone().unwrap_or_else(|| MANNEQUIN.into())
    }
}
