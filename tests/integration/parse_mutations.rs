//! Mutated files never make the readers panic, and every error names a line: the project's
//! own files always, and real files from `../shared` where it is present.

use crate::mannequin;

use mannequin::features;

use bevy_acclaim_ik::acclaim::{ParseError, motion_from_amc, parse_amc, parse_asf, skeleton_from_asf};
use bevy_acclaim_ik::kinematics::{LoadOptions, forward_kinematics};
use proptest::prelude::*;

fn read(p: &str) -> Vec<u8> {
    std::fs::read(p).unwrap()
}

/// The first `frames` frames of an AMC file.
fn head_frames(amc: &[u8], frames: usize) -> Vec<u8> {
    mannequin::head_frames(&String::from_utf8_lossy(amc), frames).into_bytes()
}

#[derive(Debug, Clone)]
enum Mutation {
    Truncate(usize),
    DeleteToken(usize),
    DuplicateToken(usize),
    DuplicateLine(usize),
    ReplaceToken(usize, String),
    InsertBytes(usize, Vec<u8>),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let garbage = prop::collection::vec(any::<u8>(), 1..8);
    let token = prop_oneof![
        Just("(".to_string()),
        Just(")".to_string()),
        Just("end".to_string()),
        Just("begin".to_string()),
        Just("root".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("nan".to_string()),
        Just("1e999".to_string()),
        Just(":bonedata".to_string()),
        Just(":hierarchy".to_string()),
        Just("dof".to_string()),
        Just("limits".to_string()),
        Just("\r".to_string()),
        Just("#".to_string()),
        "[a-z]{1,6}",
        "-?[0-9]{1,4}(\\.[0-9]{1,3})?",
    ];
    prop_oneof![
        any::<usize>().prop_map(Mutation::Truncate),
        any::<usize>().prop_map(Mutation::DeleteToken),
        any::<usize>().prop_map(Mutation::DuplicateToken),
        any::<usize>().prop_map(Mutation::DuplicateLine),
        (any::<usize>(), token).prop_map(|(i, t)| Mutation::ReplaceToken(i, t)),
        (any::<usize>(), garbage).prop_map(|(i, g)| Mutation::InsertBytes(i, g)),
    ]
}

/// Byte spans of whitespace-separated tokens.
fn token_spans(b: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut i = 0;
    while i < b.len() {
        while i < b.len() && b[i].is_ascii_whitespace() {
            i += 1;
        }
        let s = i;
        while i < b.len() && !b[i].is_ascii_whitespace() {
            i += 1;
        }
        if i > s {
            spans.push((s, i));
        }
    }
    spans
}

fn apply(src: &[u8], muts: &[Mutation]) -> Vec<u8> {
    let mut b = src.to_vec();
    for m in muts {
        let spans = token_spans(&b);
        if spans.is_empty() {
            break;
        }
        let pick = |i: usize| spans[i % spans.len()];
        match m {
            Mutation::Truncate(i) => b.truncate(i % (b.len() + 1)),
            Mutation::DeleteToken(i) => {
                let (s, e) = pick(*i);
                b.drain(s..e);
            }
            Mutation::DuplicateToken(i) => {
                let (s, e) = pick(*i);
                let t: Vec<u8> = [&b[s..e], b" "].concat();
                b.splice(s..s, t);
            }
            Mutation::DuplicateLine(i) => {
                let (s, _) = pick(*i);
                let ls = b[..s].iter().rposition(|&c| c == b'\n').map_or(0, |p| p + 1);
                let le = b[s..].iter().position(|&c| c == b'\n').map_or(b.len(), |p| s + p + 1);
                let line = b[ls..le].to_vec();
                b.splice(ls..ls, line);
            }
            Mutation::ReplaceToken(i, t) => {
                let (s, e) = pick(*i);
                b.splice(s..e, t.bytes());
            }
            Mutation::InsertBytes(i, g) => {
                let at = i % (b.len() + 1);
                b.splice(at..at, g.iter().copied());
            }
        }
    }
    b
}

fn check_error(e: &ParseError, src: &[u8]) {
    let lines = src.iter().filter(|&&c| c == b'\n' || c == b'\r').count() + 1;
    assert!(e.line >= 1 && e.line <= lines, "error line {} outside 1..={lines}: {e}", e.line);
    assert!(e.to_string().starts_with(&format!("line {}:", e.line)));
}

/// Parses and, when that works, runs the model and FK: nothing may panic.
fn exercise(asf_bytes: &[u8], amc_bytes: &[u8]) {
    let asf = match parse_asf(asf_bytes) {
        Ok(a) => a,
        Err(e) => return check_error(&e, asf_bytes),
    };
    let options = LoadOptions::default();
    let skeleton = skeleton_from_asf(&asf, &options).unwrap();
    match parse_amc(amc_bytes, &asf) {
        Ok(amc) => {
            let motion = motion_from_amc(&amc, &skeleton, &options);
            let mut world = Vec::new();
            for f in 0..motion.frame_count().min(3) {
                forward_kinematics(&skeleton, motion.frame(f), &mut world);
            }
        }
        Err(e) => check_error(&e, amc_bytes),
    }
}

struct Pair {
    asf: Vec<u8>,
    amc: Vec<u8>,
}

/// The project's own files: the mannequin with the head of its walk, and the features pair.
fn own_pairs() -> Vec<Pair> {
    vec![
        Pair { asf: read("assets/mannequin/mannequin.asf"), amc: head_frames(&read("assets/mannequin/walk.amc"), 3) },
        Pair { asf: features::ASF.into(), amc: features::AMC.into() },
    ]
}

/// Real and third-party files from `../shared`: CMU (LF and CRLF), another exporter, the
/// shared spec-features pair and a generated skeleton.
fn shared_pairs() -> Vec<Pair> {
    vec![
        Pair {
            asf: read("../shared/acclaim/cmu/02/02.asf"),
            amc: head_frames(&read("../shared/acclaim/cmu/02/02_01.amc"), 3),
        },
        Pair {
            asf: read("../shared/acclaim/cmu/35/35.asf"),
            amc: head_frames(&read("../shared/acclaim/cmu/35/35_01.amc"), 2),
        },
        Pair {
            asf: read("../shared/acclaim/variants/pyasfamc/test.asf"),
            amc: head_frames(&read("../shared/acclaim/variants/pyasfamc/test.amc"), 2),
        },
        Pair {
            asf: read("../shared/acclaim/synthetic/spec_features.asf"),
            amc: read("../shared/acclaim/synthetic/spec_features.amc"),
        },
        Pair {
            asf: read("../shared/acclaim/generated/s103.asf"),
            amc: head_frames(&read("../shared/acclaim/generated/s103.amc"), 2),
        },
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1500, ..ProptestConfig::default() })]

    #[test]
    fn mutated_asf_never_panics(which in 0usize..2, muts in prop::collection::vec(mutation(), 1..4)) {
        let p = &own_pairs()[which];
        exercise(&apply(&p.asf, &muts), &p.amc);
    }

    #[test]
    fn mutated_amc_never_panics(which in 0usize..2, muts in prop::collection::vec(mutation(), 1..4)) {
        let p = &own_pairs()[which];
        exercise(&p.asf, &apply(&p.amc, &muts));
    }

    #[test]
    #[ignore = "needs ../shared (real files)"]
    fn mutated_shared_files_never_panic(
        which in 0usize..5,
        on_asf in any::<bool>(),
        muts in prop::collection::vec(mutation(), 1..4),
    ) {
        let p = &shared_pairs()[which];
        if on_asf { exercise(&apply(&p.asf, &muts), &p.amc) } else { exercise(&p.asf, &apply(&p.amc, &muts)) }
    }
}

#[test]
fn every_prefix_of_a_small_file_is_handled() {
    let (asf, amc) = (features::ASF.as_bytes(), features::AMC.as_bytes());
    for cut in 0..=asf.len() {
        exercise(&asf[..cut], amc);
    }
    for cut in 0..=amc.len() {
        exercise(asf, &amc[..cut]);
    }
}
