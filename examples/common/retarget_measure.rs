//! How well a retarget carries a motion: segment directions in each character's frame (built
//! from its rest: up from the hips to the neck, left from the right hip to the left; carried
//! by its pelvis's turn, so that a rest lying down compares as one standing), the
//! slide and height of planted feet, and pops (a joint turning more than its source did).
//! Shared by `retarget_bench` and the tests that read ../shared.

#![allow(dead_code)]

use bevy_acclaim_ik::kinematics::retarget::{Humanoid, Retarget, RetargetPose};
use bevy_acclaim_ik::kinematics::{BoneWorld, forward_kinematics};
use glam::{DQuat, DVec3};

/// The segment groups compared, in report order.
pub const GROUPS: [&str; 4] = ["arms", "spine", "head", "legs"];

/// The errors gathered over a motion.
#[derive(Debug, Default)]
pub struct RetargetMeasure {
    /// Angle errors in degrees, per group of [`GROUPS`].
    pub angles: [Vec<f64>; 4],
    /// Each stance's largest slide beyond the source's own (scaled), in target units.
    pub slides: Vec<f64>,
    /// Each planted frame's height error of the ball, in target units.
    pub heights: Vec<f64>,
    /// The frames × joints where a joint turned more than its source plus 5°.
    pub pops: usize,
    /// The largest turn beyond the source's, degrees.
    pub worst_pop: f64,
    last: Option<Frame>,
    stance: [Option<Stance>; 2],
    source_rest: Vec<BoneWorld>,
}

#[derive(Debug)]
struct Frame {
    target_local: Vec<DQuat>,
    source_local: Vec<DQuat>,
    source_world: Vec<DQuat>,
}

impl Frame {
    /// Source bone `b`'s turn under source bone `p`.
    fn source_span(&self, p: usize, b: usize) -> DQuat {
        (self.source_world[p].inverse() * self.source_world[b]).normalize()
    }
}

#[derive(Debug, Clone, Copy)]
struct Stance {
    target: DVec3,
    source: DVec3,
    worst: f64,
}

/// The segments compared: (group, from bone, to bone).
fn segments(h: &Humanoid) -> Vec<(usize, usize, usize)> {
    let mut out = Vec::new();
    let base = h.neck.first().copied().or(h.head);
    if let Some(b) = base {
        out.push((1, h.hips, b));
        if let (Some(head), true) = (h.head, !h.neck.is_empty()) {
            out.push((2, b, head));
        }
    }
    for l in &h.sides {
        out.push((0, l.upper_arm, l.forearm));
        if let Some(hand) = l.hand {
            out.push((0, l.forearm, hand));
        }
        out.push((3, l.thigh, l.shin));
        out.push((3, l.shin, l.foot));
    }
    out
}

fn locals(world: &[BoneWorld], parents: impl Iterator<Item = Option<usize>>) -> Vec<DQuat> {
    parents
        .enumerate()
        .map(|(j, p)| {
            let w = DQuat::from_mat3(&world[j].rotation);
            p.map_or(w, |p| DQuat::from_mat3(&world[p].rotation).inverse() * w).normalize()
        })
        .collect()
}

fn turn(a: DQuat, b: DQuat) -> f64 {
    a.angle_between(b).to_degrees()
}

impl RetargetMeasure {
    /// Adds one frame: the source's placement and the retarget's answer.
    pub fn add(&mut self, r: &Retarget, source: &[BoneWorld], out: &RetargetPose, in_place: bool) {
        if self.source_rest.is_empty() {
            let s = r.source();
            forward_kinematics(s, &vec![0.0; s.dof_count()], &mut self.source_rest);
        }
        let [sh, th] = r.humanoids();
        let [sf, tf] = r.frames();
        // Each character's frame from its rest, carried by its pelvis's turn this frame.
        let carried = |w: &BoneWorld, rest: &BoneWorld, f: DQuat| {
            DQuat::from_mat3(&(w.rotation * rest.rotation.transpose())).normalize() * f
        };
        let sq = carried(&source[sh.hips], &self.source_rest[sh.hips], sf.rotation);
        let tq = carried(&out.world[th.hips], &r.target_rest()[th.hips], tf.rotation);
        let (ss, ts) = (segments(sh), segments(th));
        for (&(g, a, b), &(_, c, d)) in ss.iter().zip(&ts) {
            let dir =
                |w: &[BoneWorld], f: DQuat, a: usize, b: usize| (f.inverse() * (w[b].start - w[a].start)).normalize();
            let (x, y) = (dir(source, sq, a, b), dir(&out.world, tq, c, d));
            if x.is_finite() && y.is_finite() {
                self.angles[g].push(x.angle_between(y).to_degrees());
            }
        }
        // Planted feet: the slide over each stance, and the ball's height over its rest.
        for side in 0..2 {
            let (tb, sb) = (th.sides[side].leg().ball(&out.world), sh.sides[side].leg().ball(source));
            let [s_rest, t_rest] = r.standing_ball_heights()[side];
            if !out.planted[side] {
                if let Some(s) = self.stance[side].take() {
                    self.slides.push(s.worst);
                }
                continue;
            }
            // Heights above the floors (the target's along +Y, the source's along its up),
            // over the balls' standing heights.
            let t_height = (tb - r.target_origin()).y - t_rest;
            let s_height = ((sb - r.source_origin()).dot(r.source_up()) - s_rest) * r.scale();
            self.heights.push((t_height - s_height).abs());
            if in_place {
                continue;
            }
            let across = |v: DVec3, up: DVec3| v - up * v.dot(up);
            let sb = r.to_target(sb);
            let s = self.stance[side].get_or_insert(Stance { target: tb, source: sb, worst: 0.0 });
            let slide = across(tb - s.target, DVec3::Y).length() - across(sb - s.source, DVec3::Y).length();
            s.worst = s.worst.max(slide);
        }
        // Pops: each target joint's turn this frame against its source's plus 5°.
        let now = Frame {
            target_local: out.local.clone(),
            source_local: locals(source, r.source().bones().iter().map(|b| b.parent)),
            source_world: source.iter().map(|w| DQuat::from_mat3(&w.rotation).normalize()).collect(),
        };
        if let Some(last) = &self.last {
            for j in 0..now.target_local.len() {
                let t = turn(now.target_local[j], last.target_local[j]);
                // The source bones it follows turn, and so does the span from the source bone
                // its parent follows (a target without a clavicle turns its upper arm with the
                // source's clavicle and upper arm together).
                let parent = r.target().bones()[j].parent.and_then(|p| r.followed(p)).map(|[_, p]| p);
                let allowed = r.followed(j).map_or(0.0, |[a, b]| {
                    let span = parent.map_or(0.0, |p| turn(now.source_span(p, b), last.source_span(p, b)));
                    turn(now.source_local[a], last.source_local[a])
                        .max(turn(now.source_local[b], last.source_local[b]))
                        .max(span)
                });
                if t > allowed + 5.0 {
                    self.pops += 1;
                }
                self.worst_pop = self.worst_pop.max(t - allowed);
            }
        }
        self.last = Some(now);
    }

    /// Ends the open stances.
    pub fn finish(&mut self) {
        for s in &mut self.stance {
            if let Some(s) = s.take() {
                self.slides.push(s.worst);
            }
        }
    }
}

/// The `q`-quantile of `v` (0 for an empty list).
pub fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[((s.len() - 1) as f64 * q).round() as usize]
}
