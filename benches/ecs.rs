//! One ECS frame (Playback + Solve + Forward + Sync) at 1000 reaching characters.

use bevy::prelude::*;
use bevy_acclaim_ik::prelude::*;
use criterion::{Criterion, criterion_group, criterion_main};
use std::time::Duration;

fn frame(c: &mut Criterion) {
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, AssetPlugin::default(), TransformPlugin, AcclaimIkPlugin::default()));
    app.insert_resource(bevy::time::TimeUpdateStrategy::ManualDuration(Duration::from_millis(16)));
    let skeleton: Handle<SkeletonAsset> = app.world().resource::<AssetServer>().load("mannequin/mannequin.asf");
    let n = 1000;
    let mut balls = Vec::new();
    for i in 0..n {
        let origin = Vec3::new((i % 32) as f32 * 2.2, 0.0, (i / 32) as f32 * 2.2);
        let ball = app.world_mut().spawn(Transform::from_translation(origin + Vec3::new(-0.56, 0.45, 0.22))).id();
        let mut ch = AcclaimCharacter::new(skeleton.clone());
        ch.spawn_bones = false;
        app.world_mut().spawn((
            ch,
            Transform::from_translation(origin),
            IkChains(vec![IkChain::new("lowerback", "rfingers", ball)]),
        ));
        balls.push((ball, origin));
    }
    for _ in 0..10_000 {
        app.update();
        let world = app.world_mut();
        if world.query::<&bevy_acclaim_ik::ecs::SpawnedSkeleton>().iter(world).count() == n {
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    let mut k = 0u32;
    c.bench_function("ecs_frame_1k_characters", |b| {
        b.iter(|| {
            k += 1;
            let t = k as f32 * 0.016;
            for (i, (ball, origin)) in balls.iter().enumerate() {
                let a = t * 1.5 + i as f32 * 0.37;
                app.world_mut().get_mut::<Transform>(*ball).unwrap().translation =
                    *origin + Vec3::new(-0.56 + 0.14 * a.cos(), 0.45 + 0.11 * (0.7 * a).sin(), 0.22 + 0.14 * a.sin());
            }
            app.update();
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = frame
}
criterion_main!(benches);
