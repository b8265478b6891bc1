//! The solver against central differences and the forward pass.

use super::*;
use crate::acclaim::{parse_amc, parse_asf};
use crate::kinematics::{LoadOptions, Motion, forward_kinematics};

fn load(asf: &str, amc: &str) -> (Skeleton, Motion) {
    let root = env!("CARGO_MANIFEST_DIR");
    load_bytes(&std::fs::read(format!("{root}/{asf}")).unwrap(), &std::fs::read(format!("{root}/{amc}")).unwrap())
}

fn load_bytes(asf: &[u8], amc: &[u8]) -> (Skeleton, Motion) {
    let a = parse_asf(asf).unwrap();
    let m = parse_amc(amc, &a).unwrap();
    let o = LoadOptions::default();
    let s = Skeleton::from_asf(&a, &o).unwrap();
    let motion = Motion::from_amc(&m, &s, &o);
    (s, motion)
}

/// A tiny deterministic generator (no dev-dependency needed in unit tests).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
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
    let mut checked = 0;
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
            for _ in 0..3 {
                let pose = random_pose(&s, &base, &mut rng);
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
                let n = solver.dofs.len();
                let scale = chain.reach.max(1.0);
                for k in 0..n {
                    let h = 1e-6;
                    let idx = solver.dofs[k].index;
                    let (mut a, mut b) = (pose.clone(), pose.clone());
                    a[idx] += h;
                    b[idx] -= h;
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
