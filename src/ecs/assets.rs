//! Bevy assets and loaders for `.asf` skeletons and `.amc` motions.

use crate::acclaim::{Asf, ParseError, Warning, motion_from_amc, parse_amc, parse_asf, skeleton_from_asf};
use crate::bvh::{BvhError, motion_from_bvh, parse_bvh, skeleton_from_bvh};
use crate::kinematics::{LoadOptions, Motion, Skeleton, SkeletonError};
use bevy::asset::io::Reader;
use bevy::asset::{AssetLoader, LoadContext, LoadDirectError};
use bevy::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// A skeleton loaded from an `.asf` or a `.bvh` file.
#[derive(Asset, TypePath, Debug, Clone)]
pub struct SkeletonAsset {
    /// The ASF as parsed, which `.amc` motions are read against (`None` for a `.bvh`,
    /// whose motion is the sub-asset `FILE.bvh#motion`).
    pub asf: Option<Arc<Asf>>,
    /// The model (shared, so characters clone it cheaply).
    pub skeleton: Arc<Skeleton>,
    /// The parser's warnings (unknown keywords and such).
    pub warnings: Vec<Warning>,
}

/// A motion: an `.amc` file read against its `.asf`, or the motion of a `.bvh` file (the
/// sub-asset `FILE.bvh#motion`).
#[derive(Asset, TypePath, Debug, Clone)]
pub struct MotionAsset {
    /// Frames in model units.
    pub motion: Arc<Motion>,
    /// The parser's warnings.
    pub warnings: Vec<Warning>,
}

/// Settings of the `.asf` loader (also settable in `.meta` files).
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct AsfSettings {
    /// Multiplies raw lengths and translations.
    pub scale: f64,
}

impl Default for AsfSettings {
    fn default() -> Self {
        Self { scale: 1.0 }
    }
}

/// Settings of the `.amc` loader (also settable in `.meta` files).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct AmcSettings {
    /// The `.asf` to read the motion against, relative to the `.amc`'s folder.
    /// Empty means the CMU naming: `02_01.amc` → `02.asf`, `07_05-walk.amc` → `07-walk.asf`.
    pub skeleton: String,
    /// Multiplies raw translations; must match the skeleton's scale.
    pub scale: f64,
    /// Frames per second (not stored in AMC files).
    pub frame_rate: f64,
}

impl Default for AmcSettings {
    fn default() -> Self {
        Self { skeleton: String::new(), scale: 1.0, frame_rate: 120.0 }
    }
}

/// Why an Acclaim asset failed to load.
#[derive(Debug, thiserror::Error)]
pub enum AcclaimAssetError {
    /// Reading the bytes failed.
    #[error("could not read the file: {0}")]
    Io(#[from] std::io::Error),
    /// The file does not parse; the message names the line.
    #[error("{path}: {error}")]
    Parse {
        /// Asset path.
        path: String,
        /// The parse error.
        error: ParseError,
    },
    /// A loader setting is out of range (from code or a `.meta` file).
    #[error("{path}: {what}")]
    Settings {
        /// Asset path.
        path: String,
        /// Which setting, and what it must be.
        what: &'static str,
    },
    /// The skeleton of a motion could not be loaded.
    #[error("skeleton for {path}: {error}")]
    Skeleton {
        /// Asset path of the motion.
        path: String,
        /// Nested load error.
        error: Box<LoadDirectError>,
    },
    /// A `.bvh` file does not parse; the message names the line.
    #[error("{path}: {error}")]
    Bvh {
        /// Asset path.
        path: String,
        /// The parse error.
        error: BvhError,
    },
    /// The file parses but is not a usable model (a scale that makes a length infinite).
    #[error("{path}: {error}")]
    Model {
        /// Asset path.
        path: String,
        /// Why.
        error: SkeletonError,
    },
}

/// Loads `.asf` files into [`SkeletonAsset`]s.
#[derive(Default, TypePath)]
pub struct AsfLoader;

impl AssetLoader for AsfLoader {
    type Asset = SkeletonAsset;
    type Settings = AsfSettings;
    type Error = AcclaimAssetError;

    async fn load(
        &self,
        reader: &mut dyn Reader,
        settings: &AsfSettings,
        load_context: &mut LoadContext<'_>,
    ) -> Result<SkeletonAsset, AcclaimAssetError> {
        let path = load_context.path().to_string();
        check_scale(&path, settings.scale)?;
        let mut bytes = Vec::new();
        reader.read_to_end(&mut bytes).await?;
        let asf = parse_asf(&bytes).map_err(|error| AcclaimAssetError::Parse { path: path.clone(), error })?;
        log_warnings(&path, &asf.warnings);
        let options = LoadOptions { scale: settings.scale, ..LoadOptions::default() };
        let skeleton = Arc::new(
            skeleton_from_asf(&asf, &options)
                .map_err(|error| AcclaimAssetError::Model { path: path.clone(), error })?,
        );
        Ok(SkeletonAsset { warnings: asf.warnings.clone(), asf: Some(Arc::new(asf)), skeleton })
    }

    fn extensions(&self) -> &[&str] {
        &["asf", "ASF"]
    }
}

/// Settings of the `.bvh` loader (also settable in `.meta` files).
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct BvhSettings {
    /// Multiplies offsets and position values.
    pub scale: f64,
}

impl Default for BvhSettings {
    fn default() -> Self {
        Self { scale: 1.0 }
    }
}

/// Loads `.bvh` files into a [`SkeletonAsset`], with the motion as the sub-asset
/// `FILE.bvh#motion` (at `1 / Frame Time` fps).
#[derive(Default, TypePath)]
pub struct BvhLoader;

impl AssetLoader for BvhLoader {
    type Asset = SkeletonAsset;
    type Settings = BvhSettings;
    type Error = AcclaimAssetError;

    async fn load(
        &self,
        reader: &mut dyn Reader,
        settings: &BvhSettings,
        load_context: &mut LoadContext<'_>,
    ) -> Result<SkeletonAsset, AcclaimAssetError> {
        let path = load_context.path().to_string();
        check_scale(&path, settings.scale)?;
        let mut bytes = Vec::new();
        reader.read_to_end(&mut bytes).await?;
        let bvh = parse_bvh(&bytes).map_err(|error| AcclaimAssetError::Bvh { path: path.clone(), error })?;
        let options = LoadOptions { scale: settings.scale, ..LoadOptions::default() };
        let skeleton = skeleton_from_bvh(&bvh, &options)
            .map_err(|error| AcclaimAssetError::Model { path: path.clone(), error })?;
        let motion = MotionAsset { motion: Arc::new(motion_from_bvh(&bvh, &options)), warnings: Vec::new() };
        load_context.add_labeled_asset("motion", motion);
        Ok(SkeletonAsset { asf: None, skeleton: Arc::new(skeleton), warnings: Vec::new() })
    }

    fn extensions(&self) -> &[&str] {
        &["bvh", "BVH"]
    }
}

/// Loads `.amc` files into [`MotionAsset`]s, reading their `.asf` as a dependency.
#[derive(Default, TypePath)]
pub struct AmcLoader;

fn check_scale(path: &str, scale: f64) -> Result<(), AcclaimAssetError> {
    if scale.is_finite() && scale > 0.0 {
        Ok(())
    } else {
        Err(AcclaimAssetError::Settings { path: path.into(), what: "scale must be a positive number" })
    }
}

/// The parser's warnings go to the log, each with its file and line.
fn log_warnings(path: &str, warnings: &[Warning]) {
    for w in warnings {
        warn!("{path}: line {}: {}", w.line, w.message);
    }
}

/// The CMU naming: `02_01.amc` → `02.asf`, `07_05-walk.amc` → `07-walk.asf`.
fn default_skeleton_name(amc: &str) -> String {
    let file = amc.rsplit(['/', '\\']).next().unwrap_or(amc);
    let stem = file.rsplit_once('.').map_or(file, |(s, _)| s);
    match stem.split_once('_') {
        Some((subject, rest)) => match rest.split_once('-') {
            Some((_, kind)) => format!("{subject}-{kind}.asf"),
            None => format!("{subject}.asf"),
        },
        None => format!("{stem}.asf"),
    }
}

impl AssetLoader for AmcLoader {
    type Asset = MotionAsset;
    type Settings = AmcSettings;
    type Error = AcclaimAssetError;

    async fn load(
        &self,
        reader: &mut dyn Reader,
        settings: &AmcSettings,
        load_context: &mut LoadContext<'_>,
    ) -> Result<MotionAsset, AcclaimAssetError> {
        let path = load_context.path().to_string();
        check_scale(&path, settings.scale)?;
        if !(settings.frame_rate.is_finite() && settings.frame_rate > 0.0) {
            return Err(AcclaimAssetError::Settings { path, what: "frame_rate must be a positive number" });
        }
        let mut bytes = Vec::new();
        reader.read_to_end(&mut bytes).await?;
        let name = if settings.skeleton.is_empty() {
            default_skeleton_name(&load_context.path().path().to_string_lossy())
        } else {
            settings.skeleton.clone()
        };
        let skeleton_path = load_context
            .path()
            .resolve_embed_str(&name)
            .map_err(|e| AcclaimAssetError::Io(std::io::Error::new(std::io::ErrorKind::InvalidInput, e.to_string())))?;
        let scale = settings.scale;
        let loaded = load_context
            .load_builder()
            .with_settings(move |s: &mut AsfSettings| s.scale = scale)
            .load_value::<SkeletonAsset>(skeleton_path)
            .await
            .map_err(|error| AcclaimAssetError::Skeleton { path: path.clone(), error: Box::new(error) })?;
        let SkeletonAsset { asf, skeleton, .. } = loaded.get();
        let Some(asf) = asf.as_deref() else {
            return Err(AcclaimAssetError::Settings { path, what: "the skeleton of an .amc must be an .asf" });
        };
        let skeleton: &Skeleton = skeleton;
        let amc = parse_amc(&bytes, asf).map_err(|error| AcclaimAssetError::Parse { path: path.clone(), error })?;
        log_warnings(&path, &amc.warnings);
        let options = LoadOptions { scale, frame_rate: settings.frame_rate };
        Ok(MotionAsset { motion: Arc::new(motion_from_amc(&amc, skeleton, &options)), warnings: amc.warnings })
    }

    fn extensions(&self) -> &[&str] {
        &["amc", "AMC"]
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn cmu_skeleton_names() {
        assert_eq!(super::default_skeleton_name("acclaim/cmu/02/02_01.amc"), "02.asf");
        assert_eq!(super::default_skeleton_name("backflip.amc"), "backflip.asf");
        assert_eq!(super::default_skeleton_name("cmu/07/07_05-walk.amc"), "07-walk.asf");
    }
}
