//! The pelvis: which of its translation dofs raise it, and by how much.

use super::Leg;
use crate::kinematics::ik::IkError;
use crate::kinematics::{BoneWorld, Skeleton, forward_kinematics};
use glam::{DMat3, DVec3};

/// The pelvis (the legs' nearest common ancestor with translation dofs): how much of
/// each translation dof raises it by one unit.
pub(super) fn pelvis_raise(
    skeleton: &Skeleton,
    legs: &[Leg],
    rest: &[f64],
    world: &[BoneWorld],
) -> Result<Vec<(usize, f64)>, IkError> {
    let bones = skeleton.bones();
    let translations = |b: usize| -> Vec<usize> {
        let bone = &bones[b];
        (0..bone.dofs.len())
            .filter(|&k| bone.dofs[k].translation_axis().is_some())
            .map(|k| bone.dof_offset + k)
            .collect()
    };
    let mut at = bones[legs[0].thigh].parent;
    while let Some(b) = at {
        let dofs = translations(b);
        if dofs.len() == 3 && legs.iter().all(|l| skeleton.is_ancestor_or_self(b, l.thigh)) {
            // The world move of the pelvis's joint per unit of each dof.
            let mut pose = rest.to_vec();
            let mut moved = Vec::new();
            let mut columns = [DVec3::ZERO; 3];
            for (c, &d) in columns.iter_mut().zip(&dofs) {
                pose[d] += 1.0;
                forward_kinematics(skeleton, &pose, &mut moved);
                *c = moved[b].start - world[b].start;
                pose[d] -= 1.0;
            }
            let m = DMat3::from_cols(columns[0], columns[1], columns[2]);
            if m.determinant().abs() < 1e-12 {
                break;
            }
            let per = m.inverse() * DVec3::Y;
            return Ok(dofs.into_iter().zip(per.to_array()).collect());
        }
        at = bones[b].parent;
    }
    Err(IkError::BadProblem("the legs need a pelvis above them with three translation dofs"))
}
