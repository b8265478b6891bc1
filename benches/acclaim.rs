//! Parser throughput.

use bevy_acclaim_ik::acclaim::{parse_amc, parse_asf};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;

fn parse(c: &mut Criterion) {
    let asf_bytes = std::fs::read("assets/acclaim/cmu/07/07-walk.asf").unwrap();
    let amc_bytes = std::fs::read("assets/acclaim/cmu/07/07_05-walk.amc").unwrap();
    let asf = parse_asf(&asf_bytes).unwrap();
    let mut g = c.benchmark_group("parse");
    g.throughput(Throughput::Bytes(amc_bytes.len() as u64));
    g.bench_function("amc_07_05_walk", |b| b.iter(|| parse_amc(black_box(&amc_bytes), &asf).unwrap()));
    g.throughput(Throughput::Bytes(asf_bytes.len() as u64));
    g.bench_function("asf_07_walk", |b| b.iter(|| parse_asf(black_box(&asf_bytes)).unwrap()));
    g.finish();
}

criterion_group!(benches, parse);
criterion_main!(benches);
