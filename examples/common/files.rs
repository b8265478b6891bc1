//! The character's files: the project's mannequin, `--asf PATH [--amc PATH] [--scale S]`, or
//! `--bvh PATH [--scale S]`.
//! Needs no renderer, so the headless crowd uses it too.

#![allow(dead_code)]

use bevy::asset::io::{AssetSource, AssetSourceBuilder};
use bevy::prelude::*;
use bevy_acclaim_ik::prelude::*;
use std::path::{Path, PathBuf};

/// The mannequin, in metres.
pub const MANNEQUIN: &str = "mannequin/mannequin.asf";
/// Asset sources of files named on the command line, each rooted at the file's folder.
const ASF_SOURCE: &str = "user-asf";
const AMC_SOURCE: &str = "user-amc";
const BVH_SOURCE: &str = "user-bvh";

/// Which skeleton and motion a scene loads: the project's mannequin (metres), or
/// `--asf PATH [--amc PATH] [--scale S]`, for example a CMU subject at `--scale 0.0564`.
#[derive(Debug, Clone, Default)]
pub struct CharacterFiles {
    /// The user's `.asf`, if named.
    pub asf: Option<PathBuf>,
    /// The user's `.amc`, if named.
    pub amc: Option<PathBuf>,
    /// The user's `.bvh` (skeleton and motion in one), if named.
    pub bvh: Option<PathBuf>,
    /// Scale of the user's files (the mannequin is in metres already).
    pub scale: Option<f64>,
}

impl CharacterFiles {
    /// Reads one `--asf`, `--amc` or `--scale` value; a bad one ends the program.
    pub fn set(&mut self, flag: &str, value: &str) {
        let fail = |why: String| -> ! {
            eprintln!("{flag} {value}: {why}");
            std::process::exit(2)
        };
        match flag {
            "--scale" => match value.parse::<f64>() {
                Ok(s) if s.is_finite() && s > 0.0 => self.scale = Some(s),
                _ => fail("needs a positive number".into()),
            },
            _ => {
                let path = std::fs::canonicalize(value).unwrap_or_else(|e| fail(e.to_string()));
                if path.parent().is_none() || path.file_name().is_none() {
                    fail("not a file".into());
                }
                match flag {
                    "--asf" => self.asf = Some(path),
                    "--bvh" => self.bvh = Some(path),
                    _ => self.amc = Some(path),
                }
            }
        }
    }

    /// Ends the program on combinations that cannot work.
    pub fn check(&self) {
        if self.bvh.is_some() && (self.asf.is_some() || self.amc.is_some()) {
            eprintln!("--bvh holds the skeleton and the motion: it takes no --asf or --amc");
            std::process::exit(2);
        }
        if self.amc.is_some() && self.asf.is_none() {
            eprintln!("--amc needs the --asf it was recorded on");
            std::process::exit(2);
        }
    }

    /// Ends the program if the user named a skeleton, for a scene of the mannequin's glTF.
    pub fn refuse(&self) {
        if self.asf.is_some() || self.bvh.is_some() || self.scale.is_some() {
            eprintln!(
                "this example runs the mannequin's glTF: --asf, --amc, --bvh and --scale are for \
                 reach_ball, mocap_reach, obstacles, walk_terrain and retarget"
            );
            std::process::exit(2);
        }
    }

    /// Registers an asset source for each file the user named (no watcher); call before
    /// `DefaultPlugins`.
    pub fn register_sources(&self, app: &mut App) {
        for (id, file) in [(ASF_SOURCE, &self.asf), (AMC_SOURCE, &self.amc), (BVH_SOURCE, &self.bvh)] {
            if let Some(dir) = file.as_deref().and_then(Path::parent) {
                let reader = AssetSource::get_default_reader(dir.to_string_lossy().into_owned());
                app.register_asset_source(id, AssetSourceBuilder::new(reader));
            }
        }
    }

    /// Scale of the skeleton and motion.
    pub fn scale(&self) -> f64 {
        self.scale.unwrap_or(1.0)
    }

    /// Loads the skeleton: the user's `--bvh` or `--asf`, else the mannequin.
    pub fn skeleton(&self, assets: &AssetServer) -> Handle<SkeletonAsset> {
        let scale = self.scale();
        if let Some(bvh) = &self.bvh {
            let path = source_path(BVH_SOURCE, bvh);
            return assets.load_builder().with_settings(move |s: &mut BvhSettings| s.scale = scale).load(path);
        }
        assets.load_builder().with_settings(move |s: &mut AsfSettings| s.scale = scale).load(self.asf_path())
    }

    /// Loads the motion: the user's `--amc`, or with the mannequin `default_motion` (a file
    /// under `assets/mannequin/`). A user's `.asf` without `--amc` has none.
    pub fn motion(&self, assets: &AssetServer, default_motion: &str) -> Option<Handle<MotionAsset>> {
        if let Some(bvh) = &self.bvh {
            // The same file and settings as the skeleton: its `#motion` sub-asset.
            let scale = self.scale();
            let path = format!("{}#motion", source_path(BVH_SOURCE, bvh));
            return Some(assets.load_builder().with_settings(move |s: &mut BvhSettings| s.scale = scale).load(path));
        }
        let amc = match (&self.asf, &self.amc) {
            (None, _) => format!("mannequin/{default_motion}"),
            (Some(_), None) => return None,
            (Some(_), Some(amc)) => source_path(AMC_SOURCE, amc),
        };
        let scale = self.scale();
        // A user's motion reads the skeleton named here, wherever the two files are; the
        // mannequin's `.meta` names its own.
        let skeleton = self.asf.is_some().then(|| self.asf_path());
        let handle = assets
            .load_builder()
            .with_settings(move |s: &mut AmcSettings| {
                s.scale = scale;
                if let Some(skeleton) = &skeleton {
                    s.skeleton.clone_from(skeleton);
                }
            })
            .load(amc);
        Some(handle)
    }

    fn asf_path(&self) -> String {
        self.asf.as_ref().map_or_else(|| MANNEQUIN.into(), |p| source_path(ASF_SOURCE, p))
    }
}

/// `source://file-name` of a file whose folder is the source's root.
fn source_path(source: &str, file: &Path) -> String {
    format!("{source}://{}", file.file_name().unwrap_or_default().to_string_lossy())
}
