//! Parser throughput, on the mannequin's idle motion (720 frames).

use bevy_acclaim_ik::acclaim::{parse_amc, parse_asf};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;

fn parse(c: &mut Criterion) {
    let asf_bytes = std::fs::read("assets/mannequin/mannequin.asf").unwrap();
    let amc_bytes = std::fs::read("assets/mannequin/idle.amc").unwrap();
    let asf = parse_asf(&asf_bytes).unwrap();
    let mut g = c.benchmark_group("parse");
    g.throughput(Throughput::Bytes(amc_bytes.len() as u64));
    g.bench_function("amc_mannequin_idle", |b| b.iter(|| parse_amc(black_box(&amc_bytes), &asf).unwrap()));
    g.throughput(Throughput::Bytes(asf_bytes.len() as u64));
    g.bench_function("asf_mannequin", |b| b.iter(|| parse_asf(black_box(&asf_bytes)).unwrap()));
    g.finish();
}

criterion_group!(benches, parse);
criterion_main!(benches);
