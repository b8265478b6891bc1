//! The fit of the arm's swivel model ([`SwivelModel`]) on motion capture, and its error on
//! files left out of the fit (see `reach_fit`). Shared with the test that checks its
//! figures; it needs `bench.rs` and `reach_measure.rs` beside it as the crate's `bench` and
//! `reach_measure` modules.

#![allow(dead_code)]

use crate::bench::{bvh_motion, median};
use crate::reach_measure::{MIN_TRAVEL, Setup, measure_file, medians};
use bevy_acclaim_ik::kinematics::ik::{
    ARM_SWIVEL, ArmPlace, ArmSwivel, IkSettings, SwivelModel, SwivelSample, TrunkModel, TrunkSample,
};
use bevy_acclaim_ik::kinematics::{BoneWorld, HumanJoint, Side, Skeleton, forward_kinematics};

/// The ridge on the model's weights: 1e-3 fitted a model 0.1 cm nearer people held out,
/// whose pole moved enough from frame to frame to turn a tracked arm 5.1° beyond the
/// animation (the bound is 5°); 1e-2 turns it 4.2°, as the fixed pole does.
pub const RIDGE: f64 = 1e-2;

/// An arm's joints, by bone index: clavicle, upper arm, forearm, hand.
struct ArmBones {
    side: Side,
    bones: [usize; 4],
}

/// A skeleton's arms, told from their names.
fn arms(skeleton: &Skeleton) -> Vec<ArmBones> {
    let find = |want: HumanJoint| skeleton.bones().iter().position(|b| HumanJoint::from_name(&b.name) == Some(want));
    [Side::Right, Side::Left]
        .into_iter()
        .filter_map(|side| {
            let bones = [
                find(HumanJoint::Shoulder(side))?,
                find(HumanJoint::UpperArm(side))?,
                find(HumanJoint::Forearm(side))?,
                find(HumanJoint::Hand(side))?,
            ];
            Some(ArmBones { side, bones })
        })
        .collect()
}

/// A file's arms that reach: for each, its side, the names of its hand and forearm, and
/// the places of the frames where its wrist is at least [`MIN_TRAVEL`] from where it
/// starts, in the hips' frame (an arm at rest, or swinging a little in a walk, has none).
#[derive(Clone)]
pub struct Reaching {
    /// Which arm.
    pub side: Side,
    /// Its hand's and forearm's names.
    pub hand: String,
    /// Its forearm's name.
    pub forearm: String,
    /// Its joints on each frame that reaches.
    pub frames: Vec<ArmPlace>,
    /// Whether the hips stay within [`IN_PLACE`] of where they start (a reach, not a walk):
    /// only such arms are measured.
    pub in_place: bool,
}

/// How far the hips may move over a file that reaches in place, metres.
pub const IN_PLACE: f64 = 0.3;

/// The reaching arms of the `.bvh` at `path`.
pub fn reaching_arms(path: &str) -> Result<Vec<Reaching>, String> {
    let options = Setup::default().options;
    let (skeleton, motion) = bvh_motion(path, &options)?;
    let hips = skeleton
        .bones()
        .iter()
        .position(|b| HumanJoint::from_name(&b.name) == Some(HumanJoint::Hips))
        .ok_or(format!("{path}: no hips"))?;
    let world: Vec<Vec<BoneWorld>> = (0..motion.frame_count())
        .map(|f| {
            let mut w = Vec::new();
            forward_kinematics(&skeleton, motion.frame(f), &mut w);
            w
        })
        .collect();
    let in_place = world.iter().all(|w| (w[hips].start - world[0][hips].start).length() <= IN_PLACE);
    let mut out = Vec::new();
    for arm in arms(&skeleton) {
        let [clavicle, upper, lower, hand] = arm.bones;
        let local = |w: &[BoneWorld]| w[hips].rotation.transpose() * (w[hand].start - w[hips].start);
        let Some(first) = world.first().map(|w| local(w)) else { continue };
        let frames: Vec<ArmPlace> = world
            .iter()
            .filter(|w| (local(w) - first).length() >= MIN_TRAVEL)
            .map(|w| ArmPlace {
                clavicle: w[clavicle].start,
                shoulder: w[upper].start,
                elbow: w[lower].start,
                wrist: w[hand].start,
                side: arm.side,
            })
            .collect();
        if !frames.is_empty() {
            let name = |b: usize| skeleton.bones()[b].name.clone();
            out.push(Reaching { side: arm.side, hand: name(hand), forearm: name(lower), frames, in_place });
        }
    }
    Ok(out)
}

/// How far (metres) the elbow lands from the person's when the arm is swung on the
/// person's own circle (shoulder and wrist where theirs are) to the pole of `model` (the
/// fixed pole for none): what the swivel alone gets wrong, for each reaching frame.
pub fn swivel_errors(reaching: &[Reaching], model: Option<&SwivelModel>) -> Vec<f64> {
    let mut out = Vec::new();
    for place in reaching.iter().flat_map(|a| &a.frames) {
        // (The fixed pole is the model's at a swivel of 0.)
        let pole = model.map_or_else(|| place.pole_turned(0.0), |m| place.pole(m));
        let line = (place.wrist - place.shoulder).normalize();
        let off = |v: glam::DVec3| v - line * v.dot(line);
        let elbow = off(place.elbow - place.shoulder);
        let Some(pole) = pole.and_then(|p| off(p).try_normalize()) else { continue };
        out.push((pole * elbow.length() - elbow).length());
    }
    out
}

/// A Bandai file's motion and style (`dataset-2_<motion>_<style>_<take>.bvh`); the file's
/// name for both where it is not named so.
pub fn motion_and_style(path: &str) -> (String, String) {
    let name = std::path::Path::new(path).file_stem().map_or(path.to_string(), |s| s.to_string_lossy().into_owned());
    let parts: Vec<&str> = name.split('_').collect();
    match parts[..] {
        [_, motion, style, _] => (motion.to_string(), style.to_string()),
        _ => (name.clone(), name),
    }
}

/// The samples of the IK's own reaches for the in-place arms of `files` (`human_reach`'s
/// measure, with the swivel off; on the skeleton with hinged forearms where `hinged`): for
/// each start frame, the swivel about the IK's shoulder and wrist that brings its elbow
/// nearest the person's, at the IK's wrist's place seen from the shoulder where the solve
/// starts.
pub fn solved_samples(files: &[(String, Vec<Reaching>)], hinged: bool) -> Result<Vec<SwivelSample>, String> {
    let mut out = Vec::new();
    for (path, reaching) in files {
        for arm in reaching.iter().filter(|a| a.in_place) {
            let setup = Setup {
                hand: arm.hand.clone(),
                elbow: arm.forearm.clone(),
                swivel: Some(None),
                hinge_elbows: hinged,
                ..Setup::default()
            };
            let reaches = measure_file(path, &setup, &setup.settings()?)?;
            let n = reaches.len() as f64;
            for r in reaches.iter().filter(|r| r.converged) {
                let [clavicle, shoulder, elbow, wrist] = r.ik_arm;
                let ik = ArmPlace { clavicle, shoulder, elbow, wrist, side: arm.side };
                // (The person's elbow seen about the IK's line: the swivel that nears it.)
                let aimed = ArmPlace { elbow: r.person_elbow, ..ik };
                // (Seen from where the solve starts, as the solver sees it.)
                let [c, s] = r.start_arm;
                let seen = ik.reach_seen_from(c, s, ik.length());
                if let (Some(reach), Some((swivel, _)), Some((_, lever))) = (seen, aimed.swivel(), ik.swivel()) {
                    out.push(SwivelSample { reach, swivel, weight: lever * lever / n });
                }
            }
        }
    }
    Ok(out)
}

/// The model fitted on the IK's own reaches for `files`' in-place arms ([`solved_samples`]),
/// on the files' own skeleton (ball-jointed forearms, which the solver iterates) and on it
/// with hinged forearms (CMU-style, which it sets in closed form) together: what the solver
/// is asked to choose, from where it stands (its shoulder lands a few centimetres from the
/// person's, and the person's own swivel is not the best one there). With it, how many
/// samples it was fitted on.
pub fn fit(files: &[(String, Vec<Reaching>)]) -> Result<(SwivelModel, usize), String> {
    let mut samples = solved_samples(files, false)?;
    samples.extend(solved_samples(files, true)?);
    let model = SwivelModel::fit(&samples, RIDGE).ok_or_else(|| format!("no model from {} samples", samples.len()))?;
    Ok((model, samples.len()))
}

/// What a held-out fold measures: the swivel alone (the elbow on the person's circle, cm,
/// the model's and the fixed pole's medians) and the IK's solve with the model
/// (`human_reach`'s measure on each reaching arm: the elbow's median, cm, and the spine's
/// share, the IK's and the person's).
#[derive(Debug, Clone)]
pub struct Fold {
    /// Start frames of the IK's measure.
    pub starts: usize,
    /// Of them, reached.
    pub reached: usize,
    /// The swivel alone: the model's median elbow error, cm.
    pub swivel_cm: f64,
    /// The swivel alone: the fixed pole's, cm.
    pub fixed_cm: f64,
    /// The IK with the model: the elbow's median distance from the person's, cm.
    pub elbow_cm: f64,
    /// The IK with the fixed pole, cm.
    pub elbow_fixed_cm: f64,
    /// The spine's share of the turn, the IK's (with the model) and the person's.
    pub share_ik: f64,
    /// The person's.
    pub share_person: f64,
    /// Each start frame's elbow error with the model, and with the fixed pole, cm.
    pub elbows: [Vec<f64>; 2],
}

/// `model` measured on `files`, on their skeleton with hinged forearms where `hinged`.
pub fn measure(files: &[(String, Vec<Reaching>)], model: SwivelModel, hinged: bool) -> Result<Fold, String> {
    let (mut swivel, mut fixed) = (Vec::new(), Vec::new());
    let (mut with, mut without) = (Vec::new(), Vec::new());
    for (path, reaching) in files {
        let reaching: Vec<Reaching> = reaching.iter().filter(|a| a.in_place).cloned().collect();
        swivel.extend(swivel_errors(&reaching, Some(&model)));
        fixed.extend(swivel_errors(&reaching, None));
        for arm in &reaching {
            let setup = |s: ArmSwivel| Setup {
                hand: arm.hand.clone(),
                elbow: arm.forearm.clone(),
                swivel: Some(Some(s)),
                hinge_elbows: hinged,
                ..Setup::default()
            };
            let run = |s: ArmSwivel| -> Result<_, String> {
                let setup = setup(s);
                let settings: IkSettings = setup.settings()?;
                measure_file(path, &setup, &settings)
            };
            with.extend(run(ArmSwivel::Human(model))?);
            without.extend(run(ArmSwivel::Fixed(ARM_SWIVEL))?);
        }
    }
    let (elbow_cm, share_ik, share_person) = medians(&with.iter().collect::<Vec<_>>());
    let (elbow_fixed_cm, _, _) = medians(&without.iter().collect::<Vec<_>>());
    let cm = |v: &[crate::reach_measure::Reach]| v.iter().map(|r| r.elbow * 100.0).collect();
    Ok(Fold {
        elbows: [cm(&with), cm(&without)],
        starts: with.len(),
        reached: with.iter().filter(|r| r.converged).count(),
        swivel_cm: median(&mut swivel) * 100.0,
        fixed_cm: median(&mut fixed) * 100.0,
        elbow_cm,
        elbow_fixed_cm,
        share_ik,
        share_person,
    })
}

/// The reaching arms of every `.bvh` in `dir`.
pub fn load_dir(dir: &str) -> Result<Vec<(String, Vec<Reaching>)>, String> {
    crate::reach_measure::bvh_files(dir)?.into_iter().map(|f| Ok((f.clone(), reaching_arms(&f)?))).collect()
}

/// Each style left out in turn (`by_style`) or each motion: the fold's name, and the model
/// fitted on the rest measured on it (with hinged forearms where `hinged`).
pub fn held_out(
    files: &[(String, Vec<Reaching>)],
    by_style: bool,
    hinged: bool,
) -> Result<Vec<(String, Fold)>, String> {
    let mut out = Vec::new();
    for (k, test, train) in folds(files, by_style) {
        // (Walks have no reach for the IK's measure; a fold of walks alone is skipped.)
        if test.iter().all(|(_, r)| r.iter().all(|a| !a.in_place)) {
            continue;
        }
        let (model, _) = fit(&train)?;
        out.push((k, measure(&test, model, hinged)?));
    }
    Ok(out)
}

/// The people's trunk shares for `files`' in-place arms (`human_reach`'s starts): the
/// target seen from the start's shoulder, and the person's trunk turn over the turn about
/// the chain's start joint that would carry the hand onto the target (starts whose target
/// lies within 5° of the hand's line are left out: their share is ill-defined).
pub fn trunk_samples(files: &[(String, Vec<Reaching>)]) -> Result<Vec<TrunkSample>, String> {
    let mut out = Vec::new();
    for (path, reaching) in files {
        for arm in reaching.iter().filter(|a| a.in_place) {
            let setup = Setup { hand: arm.hand.clone(), elbow: arm.forearm.clone(), ..Setup::default() };
            let reaches = measure_file(path, &setup, &setup.settings()?)?;
            let n = reaches.len() as f64;
            for r in &reaches {
                if let Some(reach) = r.reach.filter(|_| r.aim > 5f64.to_radians()) {
                    out.push(TrunkSample { reach, share: r.person_trunk / r.aim, weight: 1.0 / n });
                }
            }
        }
    }
    Ok(out)
}

/// The trunk model's held-out error: each style (or motion) left out in turn, fitted on the
/// rest; each left-out sample's |share − the model's|, and the same for the rest's mean
/// share (a constant), pooled over the folds.
pub fn trunk_held_out(files: &[(String, Vec<Reaching>)], by_style: bool) -> Result<[Vec<f64>; 2], String> {
    let mut errors = [Vec::new(), Vec::new()];
    for (_, test, train) in folds(files, by_style) {
        let (test, train) = (trunk_samples(&test)?, trunk_samples(&train)?);
        if test.is_empty() {
            continue;
        }
        let model = TrunkModel::fit(&train, RIDGE).ok_or("no trunk model")?;
        let mean = train.iter().map(|s| s.share * s.weight).sum::<f64>() / train.iter().map(|s| s.weight).sum::<f64>();
        for s in &test {
            errors[0].push((model.share(s.reach) - s.share).abs());
            errors[1].push((mean - s.share).abs());
        }
    }
    Ok(errors)
}

/// Files and their reaching arms.
type Files = Vec<(String, Vec<Reaching>)>;

/// The folds of `files`, each style (`by_style`) or each motion left out in turn: its name,
/// the files left out, and the rest.
fn folds(files: &[(String, Vec<Reaching>)], by_style: bool) -> Vec<(String, Files, Files)> {
    let key = |path: &str| {
        let (motion, style) = motion_and_style(path);
        if by_style { style } else { motion }
    };
    let mut keys: Vec<String> = files.iter().map(|(p, _)| key(p)).collect();
    keys.sort();
    keys.dedup();
    keys.into_iter()
        .map(|k| {
            let (test, train): (Files, Files) = files.iter().cloned().partition(|(p, _)| key(p) == k);
            (k, test, train)
        })
        .collect()
}

/// The `--dir` (to fit on) and `--test` (never fitted) of a fit's command line.
pub fn fit_dirs() -> Result<(String, String), String> {
    let raw: Vec<String> = std::env::args().skip(1).collect();
    let (mut dir, mut test) = ("../shared/bvh/bandai_more".to_string(), "../shared/bvh/bandai".to_string());
    let mut it = raw.iter();
    while let Some(flag) = it.next() {
        let value = it.next().cloned().ok_or(format!("{flag} needs a value"))?;
        match flag.as_str() {
            "--dir" => dir = value,
            "--test" => test = value,
            other => return Err(format!("unknown argument `{other}`")),
        }
    }
    Ok((dir, test))
}
