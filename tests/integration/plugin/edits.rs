//! Chains and bodies edited while they run: the solve follows the edit, and nothing panics.

use super::*;

#[test]
fn a_stiffened_chain_follows_an_edit_of_its_ends() {
    // The right hand reaches with a stiff chest; then the chain's end becomes the left hand
    // and its ball moves in front of it: the left hand arrives (the old chain, kept with its
    // stiffness override, would keep the right hand there).
    let (mut app, character, skeleton, _) = reaching(|c| c.with_stiffness("thorax", 1.0));
    run_until(&mut app, |a| chain_status(a, character).converged);
    let w = placements(&app, character);
    let left = skeleton.bone_index("lfingers").unwrap();
    let ball = w.ends[left] + Vec3::new(0.05, 0.1, 0.15);
    let target = app.world().get::<IkChains>(character).unwrap().0[0].target.unwrap();
    app.world_mut().get_mut::<Transform>(target).unwrap().translation = ball;
    if let ChainEnds::Named { end, .. } = &mut app.world_mut().get_mut::<IkChains>(character).unwrap().0[0].ends {
        *end = "lfingers".into();
    }
    let arrived = |a: &mut App| (placements(a, character).ends[left] - ball).length() <= 1e-3;
    run_until(&mut app, arrived);
    assert!(chain_status(&app, character).converged);
}

#[test]
fn chains_that_share_bones_can_be_cleared_and_changed_while_they_run() {
    let mut app = app();
    let character = load_character(&mut app, MANNEQUIN);
    let skeleton = skeleton_of(&app, character);
    let goal = reachable_point(&skeleton);
    let ball = app.world_mut().spawn(Transform::from_translation(goal)).id();
    let pair =
        || IkChains(vec![IkChain::new("lowerback", "rfingers", ball), IkChain::new("lowerback", "lfingers", ball)]);
    app.world_mut().entity_mut(character).insert(pair());
    for _ in 0..3 {
        app.update();
    }
    // Cleared: no group is left to look up a chain that is gone.
    app.world_mut().get_mut::<IkChains>(character).unwrap().0.clear();
    app.update();
    // Back, then the second chain's stiffness changed each frame: one group, not one more a frame.
    app.world_mut().entity_mut(character).insert(pair());
    for k in 0..10 {
        let chains = &mut app.world_mut().get_mut::<IkChains>(character).unwrap().0;
        chains[1] = IkChain::new("lowerback", "lfingers", ball).with_stiffness("thorax", 0.5 + 0.04 * k as f32);
        app.update();
        assert_eq!(app.world().get::<ChainCache>(character).unwrap().group_count(), 1, "frame {k}");
    }
    assert!(all_bone_transforms_finite(&mut app));
}

#[test]
fn a_body_whose_disabled_goal_is_removed_keeps_each_goal_on_its_own_target() {
    let (mut app, character, start, skeleton) = standing_mannequin();
    let bone = |n: &str| skeleton.bone_index(n).unwrap();
    let at = start.ends[bone("rfingers")] + Vec3::new(0.0, 0.1, 0.2);
    let ball = app.world_mut().spawn(Transform::from_translation(at)).id();
    let mut pole = IkGoal::reach("lfingers", "root", ball);
    pole.enabled = false;
    let body = IkBody::new(vec![
        pole,
        IkGoal::reach("rfingers", "lowerback", ball),
        IkGoal::pin("lfoot"),
        IkGoal::pin("rfoot"),
    ]);
    app.world_mut().entity_mut(character).insert(body);
    for _ in 0..5 {
        app.update();
    }
    // The disabled goal goes: the three left are laid out as they were, at new places.
    app.world_mut().get_mut::<IkBody>(character).unwrap().goals.remove(0);
    let reached = |a: &mut App| a.world().get::<IkBodyStatus>(character).unwrap().outcome.converged;
    run_until(&mut app, reached);
    let p = placements(&app, character);
    assert!((p.ends[bone("rfingers")] - at).length() <= 1.5e-3);
    for foot in ["lfoot", "rfoot"] {
        assert!((p.ends[bone(foot)] - start.ends[bone(foot)]).length() <= 1.5e-3, "{foot} moved");
    }
}
