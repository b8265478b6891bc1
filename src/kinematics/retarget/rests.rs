//! The alignment of two rests: each character's frame (up, left, forward, hip height), and
//! for each target bone the source bones it follows and its rest turned to point the way
//! theirs do.

use super::{Drive, Humanoid};
use crate::kinematics::{BoneWorld, Skeleton};
use glam::{DMat3, DQuat, DVec3};

/// A character's own frame, from its rest: up from the hips to the neck, left from the right
/// hip to the left, forward their cross product.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CharacterFrame {
    /// Up, a unit vector.
    pub up: DVec3,
    /// The character's left, a unit vector square to up.
    pub left: DVec3,
    /// Forward, `left × up`.
    pub forward: DVec3,
    /// The frame as a rotation: its columns left, up, forward.
    pub rotation: DQuat,
    /// How far the hips stand above the lowest point of the soles at rest.
    pub hip_height: f64,
    /// The legs' length, hip to knee to ankle, the mean of the two (whatever the rest's
    /// pose): how the two characters' sizes compare.
    pub leg_length: f64,
    /// The floor under the hips at rest.
    pub origin: DVec3,
    /// How far each side's sole (left, right) lies below its foot's lowest point: 0, but
    /// for a leaf foot (its joint its only point, as a glTF foot's), whose ankle stands
    /// above the floor by its height above the rig's floor at rest (its space's origin,
    /// where that is between 0 and a fifth of the leg), else by 9 % of the leg.
    pub sole: [f64; 2],
}

impl CharacterFrame {
    /// The frame of `human`, of `skeleton`, in its rest placement `rest`. The soles' lowest
    /// point counts the feet's and the toes' joints, ends and children (an exporter's `_end`).
    pub fn new(human: &Humanoid, skeleton: &Skeleton, rest: &[BoneWorld]) -> Self {
        let hips = rest[human.hips].start;
        let top = human.neck.first().or(human.head.as_ref()).or(human.spine.last()).map(|&b| rest[b].start);
        let arms = (rest[human.sides[0].upper_arm].start + rest[human.sides[1].upper_arm].start) / 2.0;
        let up = (top.unwrap_or(arms) - hips).try_normalize().unwrap_or(DVec3::Y);
        let across = rest[human.sides[0].thigh].start - rest[human.sides[1].thigh].start;
        let across = if across.length() > 1e-9 { across } else { rest[human.sides[0].upper_arm].start - arms };
        let left = (across - up * across.dot(up)).try_normalize().unwrap_or_else(|| up.any_orthonormal_vector());
        let forward = left.cross(up);
        let rotation = DQuat::from_mat3(&DMat3::from_cols(left, up, forward)).normalize();
        let leg = |l: &super::HumanLimbs| {
            (rest[l.shin].start - rest[l.thigh].start).length() + (rest[l.foot].start - rest[l.shin].start).length()
        };
        let leg_length = ((leg(&human.sides[0]) + leg(&human.sides[1])) / 2.0).max(1e-9);
        let sole = [0, 1].map(|s| sole_depth(human, skeleton, rest, s, up, leg_length));
        let low = soles_low(human, skeleton, up, sole, |b| (rest[b].start, rest[b].end));
        // Standing: the hips over the soles' lowest point where the rest's shins hang down;
        // else (a BVH whose zero pose is not a standing one) the hips over the hip joints,
        // the legs' length and an ankle of 9 % of it.
        let hangs =
            human.sides.iter().all(|l| (rest[l.foot].start - rest[l.shin].start).normalize_or_zero().dot(up) < -0.9);
        let hip_joints = (rest[human.sides[0].thigh].start + rest[human.sides[1].thigh].start) / 2.0;
        let hip_height =
            if hangs { (hips.dot(up) - low).max(1e-9) } else { (hips - hip_joints).dot(up) + leg_length * 1.09 };
        Self { up, left, forward, rotation, hip_height, leg_length, origin: hips - up * hip_height, sole }
    }
}

/// The soles' lowest point along `up`, each side's `sole` below its foot's lowest: of the
/// feet's and toes' joints and ends and their children's joints (an exporter's `_end`),
/// from each bone's `(start, end)`.
fn soles_low(
    human: &Humanoid,
    skeleton: &Skeleton,
    up: DVec3,
    sole: [f64; 2],
    at: impl Fn(usize) -> (DVec3, DVec3),
) -> f64 {
    let at = &at;
    let side_low = |l: &super::HumanLimbs| {
        let points = [Some(l.foot), l.toes].into_iter().flatten().flat_map(|b| {
            let (start, end) = at(b);
            [start, end].into_iter().chain(skeleton.bones()[b].children.iter().map(move |&c| at(c).0))
        });
        points.map(|p| p.dot(up)).fold(f64::INFINITY, f64::min)
    };
    (0..2).map(|s| side_low(&human.sides[s]) - sole[s]).fold(f64::INFINITY, f64::min)
}

/// How far below its joint a leaf foot's sole lies (0 for a foot with toes, a length or a
/// child): the ankle's height above its space's origin at rest, where a rig stands on it
/// (between 0 and a fifth of the leg), else 9 % of the leg's length (a person's ankle
/// stands about 4 % of the stature above the sole, the hip joint about 50 %).
fn sole_depth(human: &Humanoid, skeleton: &Skeleton, rest: &[BoneWorld], side: usize, up: DVec3, leg: f64) -> f64 {
    let foot = human.sides[side].foot;
    let leaf = human.sides[side].toes.is_none()
        && skeleton.bones()[foot].children.is_empty()
        && (rest[foot].end - rest[foot].start).length() <= 1e-9 * leg;
    if !leaf {
        return 0.0;
    }
    let ankle = rest[foot].start.dot(up);
    if ankle > 0.0 && ankle < 0.2 * leg { ankle } else { 0.09 * leg }
}

/// The point a bone points at: the start of `next` if given, else of its first child placed
/// away from it, else its own end.
pub(super) fn tip(skeleton: &Skeleton, rest: &[BoneWorld], bone: usize, next: Option<usize>) -> DVec3 {
    let start = rest[bone].start;
    if let Some(n) = next {
        return rest[n].start;
    }
    skeleton.bones()[bone]
        .children
        .iter()
        .map(|&c| rest[c].start)
        .find(|p| (*p - start).length() > 1e-9)
        .unwrap_or(rest[bone].end)
}

/// The turn that takes direction `from` to `to` (the identity where either is too short).
pub(super) fn arc(from: DVec3, to: DVec3) -> DQuat {
    match (from.try_normalize(), to.try_normalize()) {
        (Some(a), Some(b)) => DQuat::from_rotation_arc(a, b),
        _ => DQuat::IDENTITY,
    }
}

/// The segments a humanoid's bones point along: per joint in [`Humanoid::joints`]'s sense,
/// the bone and the point it points at.
struct Segments {
    /// (bone, the bone whose start it points at, if that is a mapped joint)
    list: Vec<(usize, Option<usize>)>,
}

impl Segments {
    /// A limb's bones, each pointing at the next mapped joint below it.
    fn of(human: &Humanoid, side: usize) -> Segments {
        let l = &human.sides[side];
        let after_forearm = l.forearm_twist.or(l.hand);
        let after_twist = l.hand;
        let list = vec![
            (l.shoulder, Some(l.upper_arm)),
            (Some(l.upper_arm), Some(l.forearm)),
            (Some(l.forearm), after_forearm),
            (l.forearm_twist, after_twist),
            (l.hand, l.fingers),
            (l.fingers, None),
            (Some(l.thigh), Some(l.shin)),
            (Some(l.shin), Some(l.foot)),
            (Some(l.foot), l.toes),
            (l.toes, None),
        ];
        Segments { list: list.into_iter().filter_map(|(b, n)| b.map(|b| (b, n))).collect() }
    }
}

/// The direction a limb bone points in the reference pose, in the character's frame (x its
/// left, y up, z forward), by its place in the limb ([`role`]): a T-pose with the legs
/// straight down; `None` for the feet, toes and head, which keep the target's rest.
fn canonical(role: usize, side: usize) -> Option<DVec3> {
    let out = if side == 0 { DVec3::X } else { DVec3::NEG_X };
    match role {
        0..=5 => Some(out),
        6 | 7 => Some(DVec3::NEG_Y),
        _ => None,
    }
}

/// Each target bone's drive and each source bone's reference rotation (its world rotation in
/// the reference pose that both characters share: [`canonical`] for the limbs, the spine and
/// neck upright, the feet and head as the target rests them). Limbs are paired one to one by
/// their place in the limb, the spine and the neck spread over the target's segments, the
/// head and the hips one to one; the rest of the target keeps its rest. `body` turns the
/// target's rest body onto the source's, `align` the source's space to the target's.
pub(super) fn drives(
    humans: &[Humanoid; 2],
    rests: [&[BoneWorld]; 2],
    skeletons: [&Skeleton; 2],
    frames: &[CharacterFrame; 2],
    align: DQuat,
    body: DQuat,
) -> (Vec<Drive>, Vec<DQuat>) {
    let [src, tgt] = humans;
    let quat = |k: usize, b: usize| DQuat::from_mat3(&rests[k][b].rotation).normalize();
    let mut source_ref: Vec<DQuat> = (0..skeletons[0].bones().len()).map(|b| quat(0, b)).collect();
    let mut drives = vec![Drive::Rest; skeletons[1].bones().len()];
    // The target's bone `b` follows source bones `from`..`to`; `fix` turns its rest onto the
    // reference pose (after `body`).
    let mut drive = |b: usize, from: usize, to: usize, t: f64, fix: DQuat| {
        let rest = (fix * body * quat(1, b)).normalize();
        drives[b] = Drive::Turn { from, to, t, rest };
    };
    drive(tgt.hips, src.hips, src.hips, 0.0, DQuat::IDENTITY);
    for side in 0..2 {
        let (s, t) = (Segments::of(src, side), Segments::of(tgt, side));
        for &(tb, tn) in &t.list {
            let role = role(tgt, side, tb);
            let Some(&(sb, sn)) = s.list.iter().find(|(b, _)| role == self::role(src, side, *b)) else { continue };
            let from = tip(skeletons[0], rests[0], sb, sn) - rests[0][sb].start;
            let to = body * (tip(skeletons[1], rests[1], tb, tn) - rests[1][tb].start);
            // The reference direction in the source's space: canonical, or the target's rest.
            let want = match canonical(role, side) {
                Some(c) => frames[0].rotation * c,
                None => align.inverse() * to,
            };
            source_ref[sb] = (arc(from, want) * quat(0, sb)).normalize();
            drive(tb, sb, sb, 0.0, arc(to, align * want));
        }
    }
    // The spine and the neck: upright in the reference pose, their chords along the body's
    // up; the chain's turn spread over the target's segments.
    let base = |h: &Humanoid, k: usize| h.neck.first().or(h.head.as_ref()).map(|&b| rests[k][b].start);
    let head = |h: &Humanoid, k: usize| h.head.map(|b| rests[k][b].start);
    let hips = |h: &Humanoid, k: usize| Some(rests[k][h.hips].start);
    let chains = [
        (&src.spine, &tgt.spine, src.hips, [hips(src, 0), base(src, 0)], [hips(tgt, 1), base(tgt, 1)]),
        (
            &src.neck,
            &tgt.neck,
            src.spine.last().copied().unwrap_or(src.hips),
            [base(src, 0), head(src, 0)],
            [base(tgt, 1), head(tgt, 1)],
        ),
    ];
    let up = frames[0].rotation * DVec3::Y;
    for (s, t, below, [s0, s1], [t0, t1]) in chains {
        let source_fix = s0.zip(s1).map_or(DQuat::IDENTITY, |(a, b)| arc(b - a, up));
        for &b in s.iter() {
            source_ref[b] = (source_fix * quat(0, b)).normalize();
        }
        let fix = t0.zip(t1).map_or(DQuat::IDENTITY, |(c, d)| arc(body * (d - c), align * up));
        // The source chain with the bone below it first: segment k of n follows the source
        // at `(k + 1)/n` of its length in segments.
        let chain: Vec<usize> = std::iter::once(below).chain(s.iter().copied()).collect();
        let m = s.len() as f64;
        for (k, &tb) in t.iter().enumerate() {
            let x = (k + 1) as f64 / t.len() as f64 * m;
            let (i, f) = (x.floor() as usize, x.fract());
            let (from, to) = (chain[i.min(chain.len() - 1)], chain[(i + 1).min(chain.len() - 1)]);
            drive(tb, from, to, f, fix);
        }
    }
    if let (Some(sh), Some(th)) = (src.head, tgt.head) {
        let from = tip(skeletons[0], rests[0], sh, None) - rests[0][sh].start;
        let to = body * (tip(skeletons[1], rests[1], th, None) - rests[1][th].start);
        source_ref[sh] = (arc(from, align.inverse() * to) * quat(0, sh)).normalize();
        drive(th, sh, sh, 0.0, DQuat::IDENTITY);
    }
    (drives, source_ref)
}

/// A limb bone's place in its limb (0 the clavicle … 9 the toes), for pairing bones.
fn role(h: &Humanoid, side: usize, b: usize) -> usize {
    let l = &h.sides[side];
    let order = [
        l.shoulder,
        Some(l.upper_arm),
        Some(l.forearm),
        l.forearm_twist,
        l.hand,
        l.fingers,
        Some(l.thigh),
        Some(l.shin),
        Some(l.foot),
        l.toes,
    ];
    order.iter().position(|o| *o == Some(b)).unwrap_or(usize::MAX)
}

/// A chain (the spine, the neck) whose chord, from its first joint to the joint above its
/// last segment, is turned to point along the source's after the chain's turn is spread.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Chord {
    /// A bone below the chain whose segment the chord starts with (the hips), and that
    /// segment in its frame.
    lead: Option<(usize, DVec3)>,
    /// The chain's bones and their segments, each in its own frame.
    bones: Vec<(usize, DVec3)>,
    /// The source joints the source's chord runs between.
    source: (usize, usize),
}

impl Chord {
    /// The spine's chord (hips to the neck's base) and the neck's (its base to the head),
    /// where both skeletons have them.
    pub(super) fn of(humans: &[Humanoid; 2], rests: [&[BoneWorld]; 2]) -> Vec<Chord> {
        let [src, tgt] = humans;
        let base = |h: &Humanoid| h.neck.first().copied().or(h.head);
        let segment = |b: usize, next: usize| {
            let w = DQuat::from_mat3(&rests[1][b].rotation).normalize();
            w.inverse() * (rests[1][next].start - rests[1][b].start)
        };
        let chain = |bones: &[usize], top: usize| -> Vec<(usize, DVec3)> {
            let next = |k: usize| bones.get(k + 1).copied().unwrap_or(top);
            bones.iter().enumerate().map(|(k, &b)| (b, segment(b, next(k)))).collect()
        };
        let mut out = Vec::new();
        if let (Some(st), Some(tt), Some(&first)) = (base(src), base(tgt), tgt.spine.first()) {
            let lead = Some((tgt.hips, segment(tgt.hips, first)));
            out.push(Chord { lead, bones: chain(&tgt.spine, tt), source: (src.hips, st) });
        }
        if let (Some(&s0), Some(sh), Some(th)) = (src.neck.first(), src.head, tgt.head)
            && !tgt.neck.is_empty()
        {
            out.push(Chord { lead: None, bones: chain(&tgt.neck, th), source: (s0, sh) });
        }
        out
    }

    /// Turns the chain's world rotations in `world` so that its chord points along the
    /// source's, `source` the source's placement and `align` its space to the target's.
    pub(super) fn straighten(&self, world: &mut [DQuat], source: &[BoneWorld], align: DQuat) {
        let Some(want) = (align * (source[self.source.1].start - source[self.source.0].start)).try_normalize() else {
            return;
        };
        let lead = self.lead.map_or(DVec3::ZERO, |(b, v)| world[b] * v);
        // Twice: the chord's length changes a little with the turn.
        for _ in 0..2 {
            let chain: DVec3 = self.bones.iter().map(|&(b, v)| world[b] * v).sum();
            let turn = arc(chain, want * (lead + chain).length() - lead);
            for &(b, _) in &self.bones {
                world[b] = (turn * world[b]).normalize();
            }
        }
    }
}

/// The floor under a humanoid's hips in its rest placement: the hips less their height
/// along its space's up `up` (+Y, or a Z-up source's +Z), scaled by how upright the rest
/// stands where it stands upright (its up within about 25° of `up`), else the whole height.
pub(super) fn floor_under(
    human: &Humanoid,
    skeleton: &Skeleton,
    rest: &[BoneWorld],
    hip_height: f64,
    up: DVec3,
) -> DVec3 {
    let hips = rest[human.hips].start;
    let frame = CharacterFrame::new(human, skeleton, rest);
    let along = frame.up.dot(up);
    hips - up * if along > 0.9 { along * hip_height } else { hip_height }
}

/// Whether a source's space stands on +Z (a Z-up exporter's) rather than +Y: its rest's
/// up (hips to neck) and the way its hips-to-neck points over a motion (`way`, a mean of
/// unit vectors) both near +Z. A Y-up figure lying, crawling along +Z or upside down in its
/// motion stands on +Y all the same: its rest does not point +Z.
pub(super) fn stands_on_z(rest_up: DVec3, way: DVec3) -> bool {
    rest_up.z > 0.9 && way.z > 0.7
}

/// How high a humanoid's hips stand above its soles' lowest point in the reference pose,
/// along `up`, its bones' world rotations there given by `reference` (where `Some`) and
/// otherwise their rest under their parent; each side's sole `sole` below its foot's lowest
/// point ([`CharacterFrame::sole`]).
pub(super) fn reference_hip_height(
    human: &Humanoid,
    skeleton: &Skeleton,
    rest: &[BoneWorld],
    reference: &[Option<DQuat>],
    up: DVec3,
    sole: [f64; 2],
) -> f64 {
    let bones = skeleton.bones();
    let (mut turn, mut start, mut end) =
        (vec![DQuat::IDENTITY; bones.len()], vec![DVec3::ZERO; bones.len()], vec![DVec3::ZERO; bones.len()]);
    // (Parents first: a skeleton's bones need not be listed so.)
    for &j in skeleton.order() {
        let bone = &bones[j];
        let own = DQuat::from_mat3(&rest[j].rotation).normalize();
        let (parent_turn, parent_end) = match bone.parent {
            Some(p) => (turn[p], end[p]),
            None => (DQuat::IDENTITY, DVec3::ZERO),
        };
        turn[j] = match (reference[j], bone.parent) {
            (Some(q), _) => q,
            (None, Some(p)) => parent_turn * DQuat::from_mat3(&rest[p].rotation).normalize().inverse() * own,
            (None, None) => own,
        };
        start[j] = match bone.parent {
            Some(p) => {
                parent_end
                    + parent_turn
                        * DQuat::from_mat3(&rest[p].rotation).normalize().inverse()
                        * (rest[j].start - rest[p].end)
            }
            None => rest[j].start,
        };
        end[j] = start[j] + turn[j] * own.inverse() * (rest[j].end - rest[j].start);
    }
    let low = soles_low(human, skeleton, up, sole, |b| (start[b], end[b]));
    (start[human.hips].dot(up) - low).max(1e-9)
}
