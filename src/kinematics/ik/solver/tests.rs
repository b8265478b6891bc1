//! The solver against central differences and the forward pass.

use super::state::{Anchor, all_finite, ball_rotation};
use super::*;
use crate::acclaim::{motion_from_amc, parse_amc, parse_asf, skeleton_from_asf};
use crate::kinematics::ik::IkError;
use crate::kinematics::ik::limb::TwoBone;
use crate::kinematics::ik::stiffness::BodyRegion;
use crate::kinematics::test_support::Lcg;
use crate::kinematics::{LoadOptions, Motion, euler_zyx_near, forward_kinematics};
use glam::{DQuat, DVec3};

fn load(asf: &str, amc: &str) -> (Skeleton, Motion) {
    let root = env!("CARGO_MANIFEST_DIR");
    load_bytes(&std::fs::read(format!("{root}/{asf}")).unwrap(), &std::fs::read(format!("{root}/{amc}")).unwrap())
}

fn load_bytes(asf: &[u8], amc: &[u8]) -> (Skeleton, Motion) {
    let a = parse_asf(asf).unwrap();
    let m = parse_amc(amc, &a).unwrap();
    let o = LoadOptions::default();
    let s = skeleton_from_asf(&a, &o).unwrap();
    let motion = motion_from_amc(&m, &s, &o);
    (s, motion)
}

fn random_pose(s: &Skeleton, base: &[f64], rng: &mut Lcg) -> Vec<f64> {
    let mut p = base.to_vec();
    for b in s.bones() {
        for (k, c) in b.dofs.iter().enumerate() {
            if c.rotation_axis().is_some() {
                p[b.dof_offset + k] = (rng.next() - 0.5) * 3.0;
            }
        }
    }
    p
}

/// Effector position as the solver sees it (anchored for two-branch chains).
fn tip(solver: &mut IkSolver, s: &Skeleton, pose: &[f64], end: usize) -> DVec3 {
    let mut p = pose.to_vec();
    solver.update_world(s, &mut p);
    solver.world[end].end
}

#[test]
fn jacobian_matches_central_differences() {
    let cases = [
        (
            "assets/mannequin/mannequin.asf",
            "assets/mannequin/idle.amc",
            vec![
                ("lowerback", "rfingers"),
                ("lfingers", "rfingers"),
                ("root", "head"),
                ("lhipjoint", "ltoes"),
                ("rtoes", "lthumb"),
            ],
        ),
        ("assets/mannequin/mannequin.asf", "assets/mannequin/walk.amc", vec![]),
    ];
    // Random skeletons of our own: any tree, axis order, dof subset and unit.
    let generated: Vec<_> = [3, 11, 29, 47].map(random_acclaim::generate).into();
    let mut rng = Lcg(7);
    let (mut checked, mut balls) = (0, 0);
    let files = cases
        .into_iter()
        .map(|(asf, amc, named)| {
            let root = env!("CARGO_MANIFEST_DIR");
            (std::fs::read(format!("{root}/{asf}")).unwrap(), std::fs::read(format!("{root}/{amc}")).unwrap(), named)
        })
        .chain(generated.iter().map(|g| (g.asf.clone().into_bytes(), g.amc.clone().into_bytes(), vec![])));
    let models = files.map(|(asf, amc, named)| {
        let (s, m) = load_bytes(&asf, &amc);
        let base = m.frame(0).to_vec();
        let pairs: Vec<(usize, usize)> =
            named.iter().map(|(a, b)| (s.bone_index(a).unwrap(), s.bone_index(b).unwrap())).collect();
        (s, base, pairs)
    });
    // Ball joints about rotated, scaled rest frames: random glTF hierarchies.
    #[cfg(feature = "gltf")]
    let models = models.chain((0..6).map(|seed| {
        let g = random_gltf::generate(seed, 0);
        let (s, _) = crate::gltf_rig::skeleton_from_gltf(g.json.as_bytes()).unwrap();
        let base = vec![0.0; s.dof_count()];
        let pairs = vec![(s.bone_index(g.start_name()).unwrap(), s.bone_index(g.end_name()).unwrap())];
        (s, base, pairs)
    }));
    for (s, base, mut pairs) in models {
        if pairs.is_empty() {
            // Random bone pairs, both ancestor chains and chains through a common ancestor.
            let n = s.bones().len();
            for _ in 0..6 {
                pairs.push(((rng.next() * n as f64) as usize, (rng.next() * n as f64) as usize));
            }
        }
        for (start, end) in pairs {
            let Ok(chain) = Chain::new(&s, start, end) else {
                continue;
            };
            for trial in 0..3 {
                let mut pose = random_pose(&s, &base, &mut rng);
                // Ball joints near the triple's singularity too (stepped as one rotation).
                for b in s.bones().iter().filter(|b| b.ball && trial > 0) {
                    pose[b.dof_offset + 1] = if trial == 1 { 1.3 } else { -1.45 };
                }
                let mut solver = IkSolver::new();
                let target = Target::at(DVec3::ZERO);
                solver.prepare(&s, std::slice::from_ref(&chain), std::slice::from_ref(&target), false);
                solver.world.resize(s.bones().len(), BoneWorld::default());
                forward_kinematics(&s, &pose, &mut solver.world);
                solver.anchor = chain.anchored.then(|| Anchor {
                    bone: chain.start,
                    rotation: solver.world[chain.start].rotation,
                    position: solver.world[chain.start].start,
                });
                let mut p = pose.clone();
                solver.update_world(&s, &mut p);
                solver.build_jacobian();
                let n = solver.plan.dofs.len();
                let scale = chain.reach.max(1.0);
                for k in 0..n {
                    let h = 1e-6;
                    let idx = solver.plan.dofs[k].index;
                    let (mut a, mut b) = (pose.clone(), pose.clone());
                    match solver.plan.balls.iter().find(|b| b.near_lock && (b.first..b.first + 3).contains(&k)) {
                        // A ball joint's column is d(tip)/dδ for the turn M·exp(δ).
                        Some(ball) => {
                            let i = solver.plan.dofs[ball.first].index;
                            let t = [pose[i], pose[i + 1], pose[i + 2]];
                            for (p, sign) in [(&mut a, h), (&mut b, -h)] {
                                let turn = DVec3::from_array(std::array::from_fn(|j| {
                                    if j == k - ball.first { sign } else { 0.0 }
                                }));
                                let q = ball_rotation(t) * DQuat::from_scaled_axis(turn);
                                p[i..i + 3].copy_from_slice(&euler_zyx_near(q, t));
                            }
                            balls += 1;
                        }
                        None => {
                            a[idx] += h;
                            b[idx] -= h;
                        }
                    }
                    let mut probe = solver.clone();
                    let fd = (tip(&mut probe, &s, &a, end) - tip(&mut probe, &s, &b, end)) / (2.0 * h);
                    let col = solver.jac[k];
                    let err = (fd - col).length() / scale;
                    assert!(err <= 1e-6, "{:?} chain {start}->{end} dof {k}: {col} vs {fd}", s.name());
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 200, "only {checked} columns checked");
    assert!(balls > 50 || cfg!(not(feature = "gltf")), "only {balls} ball joint columns checked");
}

#[test]
fn solver_fk_matches_forward_kinematics() {
    let (s, m) = load("assets/mannequin/mannequin.asf", "assets/mannequin/walk.amc");
    let chain = Chain::from_names(&s, "root", "lfingers").unwrap();
    let mut solver = IkSolver::new();
    let settings = IkSettings { max_iterations: 0, ..IkSettings::default() };
    let mut world = Vec::new();
    // Every frame of the walk: the solver's placements are the forward pass's, to the
    // rounding of its sines (within 2 ulps of libm's).
    for f in 0..m.frame_count() {
        let mut pose = m.frame(f).to_vec();
        solver.solve(&s, &chain, &Target::at(DVec3::ZERO), &mut pose, &[], &settings).unwrap();
        forward_kinematics(&s, &pose, &mut world);
        for &b in &chain.bones {
            let (a, o) = (world[b], solver.world()[b]);
            let off = (a.start - o.start).length().max((a.end - o.end).length());
            let turn = (a.rotation - o.rotation).abs().to_cols_array().into_iter().fold(0.0, f64::max);
            assert!(off <= 1e-12 && turn <= 1e-12, "frame {f}, {}: {off:e} {turn:e}", s.bones()[b].name);
        }
    }
}

/// After a converged solve, the solver's placements of the chain and its ancestors are the
/// forward pass of the pose it leaves: for a chain iterated and then turned by the arm's
/// swivel (as one turn), and for a limb solved in closed form.
#[test]
fn the_world_after_a_solve_is_the_pose_placed() {
    let (s, m) = load("assets/mannequin/mannequin.asf", "assets/mannequin/idle.amc");
    let start = m.frame(0).to_vec();
    let (mut solver, mut rng, mut world) = (IkSolver::new(), Lcg(11), Vec::new());
    let (mut checked, mut turned) = (0, 0);
    for (from, to) in [("lowerback", "rfingers"), ("rhumerus", "rradius")] {
        let chain = Chain::from_names(&s, from, to).unwrap();
        let placed: Vec<usize> = (0..s.bones().len()).filter(|&b| s.is_ancestor_or_self(b, chain.end)).collect();
        for _ in 0..40 {
            // A target from a pose of the chain inside the limits.
            forward_kinematics(&s, &rng.chain_pose(&s, &chain, &start), &mut world);
            let target = Target::at(world[chain.end].end);
            let mut pose = start.clone();
            let settings = IkSettings::default();
            if !solver.solve(&s, &chain, &target, &mut pose, &[], &settings).unwrap().converged {
                continue;
            }
            forward_kinematics(&s, &pose, &mut world);
            for &b in &placed {
                let (a, o) = (world[b], solver.world()[b]);
                let off = (a.start - o.start).length().max((a.end - o.end).length());
                let turn = (a.rotation - o.rotation).abs().to_cols_array().into_iter().fold(0.0, f64::max);
                assert!(off <= 1e-12 && turn <= 1e-12, "{from}: {}: {off:e} {turn:e}", s.bones()[b].name);
            }
            checked += 1;
        }
        if from == "lowerback" {
            turned = solver.swivels_turned;
        }
    }
    assert!(checked >= 60, "only {checked} of 80 solves converged");
    assert!(turned >= 10, "the swivel turned in only {turned} solves: too few to tell");
}

/// The solver's pass (each bone with rotations only by the skeleton's plan) gives what the
/// general step gives, bit for bit: placements, dof axes, joints and sines.
#[test]
fn chain_pass_matches_the_general_step() {
    use crate::kinematics::forward::bone_world;
    let generated: Vec<_> = (0..40).map(random_acclaim::generate).collect();
    let mut rng = Lcg(11);
    let mut checked = 0;
    for g in &generated {
        let (s, m) = load_bytes(g.asf.as_bytes(), g.amc.as_bytes());
        let n = s.bones().len();
        for _ in 0..6 {
            let pick = |rng: &mut Lcg| ((rng.next() * n as f64) as usize).min(n - 1);
            let (a, b, c) = (pick(&mut rng), pick(&mut rng), pick(&mut rng));
            let (Ok(first), Ok(second)) = (Chain::new(&s, a, b), Chain::new(&s, a, c)) else { continue };
            // One chain (perhaps through a common ancestor), and two stacked when they can be.
            let mut sets = vec![vec![first.clone()]];
            if !first.anchored && !second.anchored {
                sets.push(vec![first, second]);
            }
            for chains in sets {
                let targets = vec![Target::at(DVec3::ZERO); chains.len()];
                let pose = random_pose(&s, m.frame(0), &mut rng);
                let mut solver = IkSolver::new();
                solver.prepare(&s, &chains, &targets, false);
                solver.world.resize(n, BoneWorld::default());
                forward_kinematics(&s, &pose, &mut solver.world);
                let mut want = solver.clone();
                solver.fk(&s, &pose);
                // The general step, for every bone, as the pass took it before the plan.
                for &i in &want.plan.fk_bones {
                    let k0 = want.plan.group_of[i];
                    want.world[i] = if k0 == u32::MAX {
                        bone_world(&s, &pose, i, &want.world, &mut |_, v| v.sin_cos(), &mut |_, _, _| {})
                    } else {
                        let w = &want.world;
                        let (dofs, axes, joints, trig) =
                            (&want.plan.dofs, &mut want.axes, &mut want.joints, &mut want.chain_trig);
                        chain_fk::general_step(&s, &pose, i, k0 as usize, w, dofs, axes, joints, trig)
                    };
                }
                let bits = |v: &mut dyn Iterator<Item = f64>| v.map(f64::to_bits).collect::<Vec<_>>();
                let world = |w: &[BoneWorld]| {
                    bits(&mut w.iter().flat_map(|b| {
                        [b.start.to_array(), b.end.to_array()].concat().into_iter().chain(b.rotation.to_cols_array())
                    }))
                };
                let vectors = |v: &[DVec3]| bits(&mut v.iter().flat_map(|a| a.to_array()));
                let sines = |v: &[(f64, (f64, f64))]| bits(&mut v.iter().flat_map(|e| [e.0, e.1.0, e.1.1]));
                assert_eq!(world(&solver.world), world(&want.world), "{:?}: bone placements", s.name());
                assert_eq!(vectors(&solver.axes), vectors(&want.axes), "{:?}: dof axes", s.name());
                assert_eq!(vectors(&solver.joints), vectors(&want.joints), "{:?}: joints", s.name());
                assert_eq!(sines(&solver.chain_trig), sines(&want.chain_trig), "{:?}: sines", s.name());
                checked += 1;
            }
        }
    }
    assert!(checked >= 100, "only {checked} chains checked");
}

/// A chain whose stiffness list is shorter than its dofs: the rest have none, on the solve
/// that sets up and on those that reuse the set-up alike.
#[test]
fn a_short_stiffness_list_leaves_the_rest_free() {
    let (s, m) = load("assets/mannequin/mannequin.asf", "assets/mannequin/idle.amc");
    let mut short = Chain::from_names(&s, "lowerback", "rfingers").unwrap();
    short.stiffness.truncate(2);
    let mut padded = short.clone();
    padded.stiffness.resize(padded.dofs.len(), 0.0);
    let mut world = Vec::new();
    forward_kinematics(&s, &random_pose(&s, m.frame(0), &mut Lcg(5)), &mut world);
    let target = Target::at(world[short.end].end);
    let mut reused = IkSolver::new();
    for solve in 0..3 {
        let (mut a, mut b) = (m.frame(0).to_vec(), m.frame(0).to_vec());
        let got = reused.solve(&s, &short, &target, &mut a, &[], &IkSettings::default()).unwrap();
        let want = IkSolver::new().solve(&s, &padded, &target, &mut b, &[], &IkSettings::default()).unwrap();
        assert_eq!((a, got.iterations), (b, want.iterations), "solve {solve}");
    }
}

/// Sines offered to a solve (a warm start's) are taken only for a dof whose value they
/// hold, bit for bit: a solve seeded with its start's own, or with the sines of nearby
/// values the pose does not have, ends exactly as an unseeded one.
#[test]
fn seeded_sines_are_taken_only_for_their_values() {
    let (s, m) = load("assets/mannequin/mannequin.asf", "assets/mannequin/idle.amc");
    let chain = Chain::from_names(&s, "lowerback", "rfingers").unwrap();
    let start = m.frame(0).to_vec();
    let mut rng = Lcg(7);
    let goal = {
        let mut w = Vec::new();
        forward_kinematics(&s, &random_pose(&s, &start, &mut rng), &mut w);
        w[chain.end].end
    };
    let target = Target { position: goal, orientation: None, weight: 1.0 };
    let settings = IkSettings::default();
    let solve = |seed: Option<Vec<(f64, (f64, f64))>>| {
        let mut solver = IkSolver::new();
        let mut pose = start.clone();
        // (A first solve sizes the buffers the seed fills.)
        solver.solve(&s, &chain, &target, &mut pose.clone(), &[], &settings).unwrap();
        if let Some(seed) = seed {
            solver.seed_chain_sin_cos(&seed);
        }
        let status = solver.solve(&s, &chain, &target, &mut pose, &[], &settings).unwrap();
        (pose, status.iterations, solver.chain_sin_cos().to_vec())
    };
    let plain = solve(None);
    let values: Vec<f64> = chain.dofs.iter().map(|d| start[d.index]).collect();
    let right = values.iter().map(|&v| (v, sin_cos_near(v))).collect();
    let wrong = values.iter().map(|&v| (v + 1e-3, sin_cos_near(v + 1e-3))).collect();
    assert_eq!(solve(Some(right)), plain);
    assert_eq!(solve(Some(wrong)), plain);
    assert!(plain.1 > 0, "the solve moved");
}

#[test]
fn all_finite_finds_any_infinity_or_nan_in_any_lane() {
    assert!(all_finite(&[]) && all_finite(&[0.0, -1.5, 1e300, f64::MIN_POSITIVE, 3.0, 4.0, 5.0]));
    for bad in [f64::INFINITY, f64::NEG_INFINITY, f64::NAN] {
        for n in 1..10 {
            for at in 0..n {
                let mut v = vec![1.0; n];
                v[at] = bad;
                assert!(!all_finite(&v), "{bad} at {at} of {n}");
            }
        }
    }
}

/// A trunk-to-fingertip chain whose target the arm alone reaches is solved in closed form:
/// no iteration, the tip on the target inside the limits; without a trunk model the trunk
/// and hand stay as they were, with the default one the spine takes a share of the turn. A
/// target the arm cannot reach alone, the trunk held, is left to the iterations.
#[test]
fn a_limb_inside_a_longer_chain_reaches_in_closed_form_and_skips_the_iterations() {
    let (s, start) = crate::kinematics::test_support::mannequin_idle();
    let chain = Chain::from_names(&s, "lowerback", "rfingers").unwrap();
    let arm = Chain::from_names(&s, "rhumerus", "rradius").unwrap();
    let spine: Vec<usize> = ["lowerback", "upperback", "thorax"].iter().map(|n| s.bone_index(n).unwrap()).collect();
    for trunk_share in [None, Some(crate::kinematics::ik::TrunkModel::HUMAN)] {
        let (mut rng, mut solver, mut world) = (Lcg(11), IkSolver::new(), Vec::new());
        let settings = IkSettings { trunk_share, ..IkSettings::default() };
        let (mut skipped, mut leaned) = (0, 0);
        for _ in 0..50 {
            let target = tip_of_an_arm_pose(&mut rng, &s, (&chain, &arm), &start, &mut world);
            let mut pose = start.clone();
            let status = solver.solve(&s, &chain, &target, &mut pose, &[], &settings).unwrap();
            assert!(status.converged, "{status:?}");
            forward_kinematics(&s, &pose, &mut world);
            assert!((world[chain.end].end - target.position).length() <= settings.tolerance);
            for d in &chain.dofs {
                let b = &s.bones()[d.bone];
                assert!(b.limits[d.index - b.dof_offset].contains(pose[d.index]), "{} left its limits", b.name);
                let held = trunk_share.is_none() || !spine.contains(&d.bone);
                if status.iterations == 0 && held && !arm.dofs.iter().any(|a| a.index == d.index) {
                    assert_eq!(pose[d.index], start[d.index], "{} moved in a closed-form reach", b.name);
                }
            }
            skipped += usize::from(status.iterations == 0);
            let moved = |b: usize| {
                let bone = &s.bones()[b];
                (bone.dof_offset..bone.dof_offset + bone.dofs.len()).any(|i| pose[i] != start[i])
            };
            leaned += usize::from(spine.iter().any(|&b| moved(b)));
        }
        assert!(skipped >= 40, "only {skipped} of 50 reaches in closed form");
        if trunk_share.is_some() {
            assert!(leaned >= 30, "the trunk leaned in only {leaned} of 50 reaches");
        } else {
            assert_eq!(leaned, 0, "a held trunk moved");
        }
    }
    // Out of the arm's reach from its shoulder: the trunk must lean, so it iterates.
    let far = beyond_the_arm(&s, &chain, &arm, &start);
    let (mut pose, mut solver) = (start.clone(), IkSolver::new());
    let held = IkSettings { trunk_share: None, ..IkSettings::default() };
    let status = solver.solve(&s, &chain, &Target::at(far), &mut pose, &[], &held).unwrap();
    assert!(status.iterations > 0, "{status:?}");
}

#[test]
fn a_closed_form_solve_refuses_settings_out_of_range_as_the_iterations_do() {
    let (s, start) = crate::kinematics::test_support::mannequin_idle();
    let mut world = Vec::new();
    forward_kinematics(&s, &start, &mut world);
    for (from, to) in [("rhumerus", "rradius"), ("lowerback", "rfingers")] {
        let chain = Chain::from_names(&s, from, to).unwrap();
        // A target the closed form reaches with the defaults: a little off the tip.
        let target = Target::at(world[chain.end].end + DVec3::new(0.0, 0.02, 0.01));
        let mut pose = start.clone();
        let status = IkSolver::new().solve(&s, &chain, &target, &mut pose, &[], &IkSettings::default()).unwrap();
        assert_eq!(status.iterations, 0, "{from}: not in closed form");
        let bad = IkSettings { max_angle_step: -0.5, ..IkSettings::default() };
        let mut pose = start.clone();
        let refused = IkSolver::new().solve(&s, &chain, &target, &mut pose, &[], &bad);
        assert!(matches!(refused, Err(IkError::BadSettings(_))), "{from}: {refused:?}");
        assert_eq!(pose, start, "{from}: a refused solve moved the pose");
    }
}

/// An arm with no closed form (a ball-jointed elbow), pulled towards its start: the trunk
/// takes the model's share of the turn as it does before a closed form, then the arm
/// iterates alone, the spine and clavicle held where the arm reaches. A target the arm
/// cannot reach so is reached by the whole chain.
#[test]
fn a_ball_elbow_arm_iterates_alone_after_the_trunks_share() {
    let (s, start) = crate::kinematics::test_support::ball_elbow_mannequin();
    let chain = Chain::from_names(&s, "lowerback", "rfingers").unwrap();
    let arm = Chain::from_names(&s, "rhumerus", "rradius").unwrap();
    assert!(TwoBone::new(&s, arm.arm.unwrap()).is_none(), "a ball elbow has no closed form");
    let region = |d: &crate::kinematics::ik::ChainDof| BodyRegion::of(&s.bones()[d.bone].name);
    let (mut rng, mut world) = (Lcg(5), Vec::new());
    for trunk_share in [Some(crate::kinematics::ik::TrunkModel::HUMAN), None] {
        let settings = IkSettings { trunk_share, ..IkSettings::default() };
        let mut solver = IkSolver::new();
        let (mut held, mut leaned, mut clavicle_moved) = (0, 0, 0);
        for _ in 0..40 {
            let target = tip_of_an_arm_pose(&mut rng, &s, (&chain, &arm), &start, &mut world);
            let mut pose = start.clone();
            let status = solver.solve(&s, &chain, &target, &mut pose, &[], &settings).unwrap();
            assert!(status.converged, "{status:?}");
            let moved = |r: BodyRegion| chain.dofs.iter().any(|d| region(d) == r && pose[d.index] != start[d.index]);
            clavicle_moved += usize::from(moved(BodyRegion::Clavicle));
            leaned += usize::from(moved(BodyRegion::Spine));
            // (Held: the spine exactly as the share turned it.)
            let mut turned = start.clone();
            forward_kinematics(&s, &start, &mut world);
            if let (Some(model), Some(a)) = (&settings.trunk_share, &chain.arm) {
                let share = super::trunk::trunk_share(a, model, target.position, &world).unwrap();
                let spine = super::trunk::spine_of(&s, &chain);
                super::trunk::turn_trunk(&spine, share, (target.position, world[chain.end].end), &mut turned, &world);
                let spine_as_turned = chain
                    .dofs
                    .iter()
                    .filter(|d| region(d) == BodyRegion::Spine)
                    .all(|d| pose[d.index] == turned[d.index]);
                held += usize::from(spine_as_turned && !moved(BodyRegion::Clavicle));
            }
        }
        if trunk_share.is_some() {
            // (Measured: 30 of 40; the rest stalled against the limits and the whole chain took them.)
            assert!(held >= 25, "the trunk held in only {held} of 40 reaches");
            assert!(leaned >= 30, "the trunk leaned in only {leaned} of 40");
        } else {
            assert!(clavicle_moved >= 20, "without a model the clavicle iterates: {clavicle_moved} of 40");
        }
    }
    // Beyond the arm from its shoulder: the whole chain reaches it.
    let far = beyond_the_arm(&s, &chain, &arm, &start);
    let mut pose = start.clone();
    let status = IkSolver::new().solve(&s, &chain, &Target::at(far), &mut pose, &[], &IkSettings::default()).unwrap();
    assert!(status.converged, "{status:?}");
    // Out of the whole chain's reach: both tries within the one iteration cap, the pose the
    // nearer answer's.
    let away = start_tip(&s, &chain, &start) + (far - start_tip(&s, &chain, &start)) * 5.0;
    let capped = IkSettings { max_iterations: 20, ..IkSettings::default() };
    let mut pose = start.clone();
    let status = IkSolver::new().solve(&s, &chain, &Target::at(away), &mut pose, &[], &capped).unwrap();
    assert!(!status.converged && status.iterations <= 20, "{status:?}");
    let error = (start_tip(&s, &chain, &pose) - away).length();
    assert!((error - status.error).abs() < 1e-9, "the pose's error {error}, the status's {}", status.error);
}

/// Where `chain`'s tip is in `pose`.
fn start_tip(s: &Skeleton, chain: &Chain, pose: &[f64]) -> DVec3 {
    let mut world = Vec::new();
    forward_kinematics(s, pose, &mut world);
    world[chain.end].end
}

/// A target at `chain`'s tip with `arm` in a random pose inside its limits, the rest at
/// `start`.
fn tip_of_an_arm_pose(
    rng: &mut Lcg,
    s: &Skeleton,
    (chain, arm): (&Chain, &Chain),
    start: &[f64],
    world: &mut Vec<crate::kinematics::BoneWorld>,
) -> Target {
    let aim = rng.chain_pose(s, arm, start);
    forward_kinematics(s, &aim, world);
    Target::at(world[chain.end].end)
}

/// A point 1.15 times the arm's length (to the fingers' tip) from its shoulder, the way
/// `chain`'s tip lies at `start`: out of the arm's reach alone.
fn beyond_the_arm(s: &Skeleton, chain: &Chain, arm: &Chain, start: &[f64]) -> DVec3 {
    let mut world = Vec::new();
    forward_kinematics(s, start, &mut world);
    let shoulder = world[arm.bones[arm.bones.len() - 1]].start;
    let reach: f64 = ["rhumerus", "rradius", "rwrist", "rhand", "rfingers"]
        .iter()
        .map(|n| s.bones()[s.bone_index(n).unwrap()].length)
        .sum();
    shoulder + (world[chain.end].end - shoulder).normalize() * 1.15 * reach
}
