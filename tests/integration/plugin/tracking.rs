//! Chains across frames: skips, solves that go on, stability and status changes.

use super::*;

#[test]
fn unchanged_goal_is_not_solved_again() {
    let (mut app, character, skeleton, _) = converged_reach();
    let before = app.world().get::<CharacterPose>(character).unwrap().values.clone();
    let solves = solve_count(&app, character);
    app.update();
    app.update();
    // Not solved again: the same answer, bit for bit, and still reported converged.
    assert_eq!(solve_count(&app, character), solves);
    assert_eq!(app.world().get::<CharacterPose>(character).unwrap().values, before);
    assert!(chain_status(&app, character).converged);
    assert_eq!(chain_status(&app, character).min_clearance, f64::INFINITY);
    // An obstacle appearing next to the arm triggers a new solve (which now sees it).
    let w = app.world().get::<BonePlacements>(character).unwrap();
    let upper = skeleton.bone_index("rhumerus").unwrap();
    let elbow = w.ends[upper];
    // Beside the elbow, off the plane of the upper arm and forearm.
    let side = away_from_body(w, &skeleton);
    app.world_mut().spawn((IkObstacle::sphere(0.03), Transform::from_translation(elbow + side * 0.035)));
    app.update();
    app.update();
    let status = chain_status(&app, character);
    assert!(status.min_clearance.is_finite() && status.min_clearance >= -1e-4, "{status:?}");
}

#[test]
fn a_change_the_chain_reads_solves_again_and_one_it_does_not_keeps_the_answer() {
    let (mut app, character, skeleton, goal) = converged_reach();
    let hand = skeleton.bone_index("rfingers").unwrap();
    let chain_dofs = |app: &App| {
        let v = &app.world().get::<CharacterPose>(character).unwrap().values;
        let b = &skeleton.bones()[skeleton.bone_index("rhumerus").unwrap()];
        v[b.dof_offset..b.dof_offset + b.dofs.len()].to_vec()
    };
    // A leg dof: not read by the chain, so its answer stays bit for bit.
    let (before, solves) = (chain_dofs(&app), solve_count(&app, character));
    let femur = &skeleton.bones()[skeleton.bone_index("lfemur").unwrap()];
    app.world_mut().get_mut::<CharacterPose>(character).unwrap().animated[femur.dof_offset] = 0.3;
    app.update();
    assert_eq!(chain_dofs(&app), before);
    assert_eq!(solve_count(&app, character), solves, "a leg change solved the arm again");
    // A root rotation moves the whole chain: the solve runs again and the hand stays on the goal.
    let root = &skeleton.bones()[0];
    let rx = root.dofs.iter().position(|c| c.rotation_axis() == Some(0)).unwrap();
    app.world_mut().get_mut::<CharacterPose>(character).unwrap().animated[root.dof_offset + rx] = 0.2;
    app.update();
    app.update();
    let end = app.world().get::<BonePlacements>(character).unwrap().ends[hand];
    assert!((end - goal).length() <= 2e-3, "hand at {end}, goal {goal}");
    assert_ne!(chain_dofs(&app), before);
}

#[test]
fn a_solve_cut_short_by_the_iteration_cap_goes_on_next_frame() {
    // (The iterations: a closed form would reach at once.)
    let iterate = IkSettings { max_iterations: 1, closed_form_limbs: false, ..default() };
    let (mut app, character, _, _) = reaching(|c| c.with_settings(iterate));
    run_until(&mut app, |a| chain_status(a, character).iterations == 1);
    assert_eq!(chain_status(&app, character).reason, StopReason::IterationCap);
    // Nothing moves, yet each frame's single iteration carries on from the last.
    run_until(&mut app, |a| chain_status(a, character).converged);
}

#[test]
fn a_chain_reports_turning_unstable() {
    let (mut app, character, _, _) = reaching(|c| c);
    let events = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let seen = events.clone();
    app.add_observer(move |ev: On<ChainStabilityChanged>| seen.lock().unwrap().push((ev.chain, ev.stable)));
    run_until(&mut app, |a| chain_status(a, character).converged);
    // Out of reach: the chain stops short, and says so once.
    let target = app.world().get::<IkChains>(character).unwrap().0[0].target.unwrap();
    app.world_mut().get_mut::<Transform>(target).unwrap().translation = Vec3::new(-5.0, 1.0, 0.0);
    for _ in 0..5 {
        app.update();
    }
    assert!(!chain_status(&app, character).converged);
    assert_eq!(*events.lock().unwrap(), [(0, true), (0, false)]);
}

#[derive(Resource, Default)]
struct StatusChanges(usize);

#[test]
fn the_status_changes_only_when_an_outcome_does() {
    let (mut app, character, _, goal) = converged_reach();
    app.init_resource::<StatusChanges>()
        .add_systems(Last, |changed: Query<(), Changed<IkChainStatus>>, mut seen: ResMut<StatusChanges>| {
            seen.0 += changed.iter().count()
        });
    app.update();
    app.world_mut().resource_mut::<StatusChanges>().0 = 0;
    for _ in 0..5 {
        app.update();
    }
    assert_eq!(app.world().resource::<StatusChanges>().0, 0, "nothing changed, yet the status was written");
    let target = app.world().get::<IkChains>(character).unwrap().0[0].target.unwrap();
    // (A target moved within reach may be met in closed form to the same last bit of
    // error, an outcome unchanged: out of reach, it changes.)
    app.world_mut().get_mut::<Transform>(target).unwrap().translation = goal + Vec3::new(-5.0, 0.0, 0.0);
    app.update();
    assert!(!chain_status(&app, character).converged);
    assert!(app.world().resource::<StatusChanges>().0 > 0);
}

#[test]
fn a_chain_turned_back_on_solves_afresh() {
    let (mut app, character, skeleton, _) = converged_reach();
    // A far obstacle: the solves see obstacles from here on.
    app.world_mut().spawn((IkObstacle::sphere(0.03), Transform::from_xyz(5.0, 5.0, 5.0)));
    run_until(&mut app, |a| chain_status(a, character).min_clearance.is_finite());
    run_until(&mut app, |a| chain_status(a, character).converged);
    let w = app.world().get::<BonePlacements>(character).unwrap().clone();
    let upper = skeleton.bone_index("rhumerus").unwrap();
    let side = away_from_body(&w, &skeleton);
    // Off: pure animation, and not converged.
    app.world_mut().get_mut::<IkChains>(character).unwrap().0[0].enabled = false;
    app.update();
    let off = chain_status(&app, character);
    assert_eq!((off.reason, off.converged), (StopReason::NotSolved, false));
    // An obstacle appears next to the elbow while the chain is off, and stays.
    let at = w.ends[upper] + side * 0.035;
    app.world_mut().spawn((IkObstacle::sphere(0.03), Transform::from_translation(at)));
    app.update();
    app.update();
    app.world_mut().get_mut::<IkChains>(character).unwrap().0[0].enabled = true;
    app.update();
    let on = chain_status(&app, character);
    assert!(on.min_clearance < 0.1, "the old answer was replayed: {on:?}");
}
