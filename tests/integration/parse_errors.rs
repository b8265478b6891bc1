//! Each parse error is triggered by a small file and names the right line.

use bevy_acclaim_ik::acclaim::{Asf, ParseError, ParseErrorKind as K, parse_amc, parse_asf, skeleton_from_asf};

const ASF: &str = "\
:version 1.10
:name tiny
:units
  mass 1.0
  length 1.0
  angle deg
:root
  order TX TY TZ RX RY RZ
  axis XYZ
  position 0 0 0
  orientation 0 0 0
:bonedata
  begin
    id 1
    name hip
    direction 0 1 0
    length 2
    axis 0 0 0 XYZ
    dof rx rz
    limits (-90 90)
           (-45 45)
  end
  begin
    id 2
    name knee
    direction 0 0 0
    length 0
    axis 0 0 0 XYZ
  end
:hierarchy
  begin
    root hip
    hip knee
  end
";

fn asf() -> Asf {
    parse_asf(ASF.as_bytes()).unwrap()
}

/// Replaces line `n` (1-based) of the tiny ASF.
fn asf_with(n: usize, text: &str) -> Result<Asf, ParseError> {
    let mut lines: Vec<&str> = ASF.lines().collect();
    lines[n - 1] = text;
    parse_asf(lines.join("\n").as_bytes())
}

fn err_asf(n: usize, text: &str) -> ParseError {
    asf_with(n, text).expect_err(text)
}

fn err_amc(text: &str) -> ParseError {
    parse_amc(text.as_bytes(), &asf()).expect_err(text)
}

#[test]
fn tiny_files_parse() {
    let a = asf();
    assert_eq!(a.bone_count(), 3);
    let m = parse_amc(b":FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 0 0 0 0 0\nhip 1 2\n2\nhip 3 4\nroot 1 1 1 1 1 1\n", &a)
        .unwrap();
    assert_eq!(m.frame_count(), 2);
    assert_eq!(m.frame(1), &[1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 3.0, 4.0]);
}

#[test]
fn bad_number() {
    let e = err_asf(17, "    length 2.x");
    assert_eq!((e.line, e.token.as_deref()), (17, Some("2.x")));
    assert!(matches!(e.kind, K::BadNumber { .. }));
    let e = err_amc("1\nroot 0 0 0 0 0 0\nhip 1 zz\n");
    assert_eq!((e.line, e.token.as_deref()), (3, Some("zz")));
    assert!(matches!(e.kind, K::BadNumber { .. }));
    assert!(e.to_string().starts_with("line 3:"), "{e}");
}

#[test]
fn missing_section() {
    let text = ASF.replace(":root", ":skin").replace("  order TX TY TZ RX RY RZ\n", "");
    let e = parse_asf(text.as_bytes()).unwrap_err();
    assert_eq!(e.kind, K::MissingSection("root"));
    let e = parse_asf(ASF.split(":hierarchy").next().unwrap().as_bytes()).unwrap_err();
    assert_eq!(e.kind, K::MissingSection("hierarchy"));
    assert_eq!(e.line, 29);
}

#[test]
fn undefined_bone_in_hierarchy() {
    let e = err_asf(33, "    hip ankle");
    assert_eq!((e.line, e.kind), (33, K::UndefinedBone("ankle".into())));
}

#[test]
fn cycle() {
    // knee is its own grandparent: hip -> knee -> hip.
    let text = ASF.replace("    root hip\n", "    knee hip\n");
    let e = parse_asf(text.as_bytes()).unwrap_err();
    assert!(matches!(e.kind, K::HierarchyCycle(_)), "{e}");
    assert!(e.line == 32 || e.line == 33, "{e}");
    let e = err_asf(32, "    root root");
    assert_eq!((e.line, e.kind), (32, K::HierarchyCycle("root".into())));
}

#[test]
fn unreachable_bone() {
    let e = err_asf(33, "");
    assert_eq!((e.line, e.kind), (23, K::Unreachable("knee".into())));
}

#[test]
fn duplicate_bone_name() {
    let e = err_asf(25, "    name hip");
    assert_eq!((e.line, e.kind), (29, K::DuplicateBone("hip".into())));
}

#[test]
fn duplicate_parent() {
    let e = err_asf(32, "    root hip knee");
    assert_eq!((e.line, e.kind), (33, K::DuplicateParent("knee".into())));
}

#[test]
fn limits_count() {
    let e = err_asf(21, "");
    assert_eq!(e.line, 22);
    assert_eq!(e.kind, K::LimitsCount { bone: "hip".into(), dofs: 2, limits: 1 });
    let e = err_asf(20, "    limits (-90 90");
    assert_eq!(e.line, 21);
}

#[test]
fn bad_keywords_and_orders() {
    let e = err_asf(18, "    axis 0 0 0 XXY");
    assert_eq!((e.line, e.token.as_deref()), (18, Some("XXY")));
    let e = err_asf(19, "    dof rx rw");
    assert_eq!((e.line, e.token.as_deref()), (19, Some("rw")));
    let e = err_asf(8, "  order TX TY TZ RX RY RX");
    assert_eq!(e.line, 8);
    let e = err_asf(16, "    direction 0 1");
    assert_eq!((e.line, e.kind), (16, K::MissingValue { expected: "three direction values" }));
    // An unknown keyword is a warning.
    let a = asf_with(14, "    colour red").unwrap();
    assert_eq!(a.warnings.len(), 1);
    assert_eq!(a.warnings[0].line, 14);
    let e = err_asf(22, "  begin");
    assert_eq!(e.line, 22);
}

#[test]
fn unterminated_block() {
    let e = err_asf(29, "");
    assert_eq!(e.kind, K::UnexpectedEof { expected: "`end` of the bone block" });
    assert_eq!(e.line, 30);
}

#[test]
fn unknown_bone_in_amc() {
    let e = err_amc("1\nroot 0 0 0 0 0 0\nhip 1 2\nelbow 4\n");
    assert_eq!((e.line, e.kind), (4, K::UnknownBone("elbow".into())));
}

#[test]
fn wrong_value_count() {
    let e = err_amc(":DEGREES\n1\nroot 0 0 0 0 0 0\nhip 1 2 3\n");
    assert_eq!(e.line, 4);
    assert_eq!(e.kind, K::WrongValueCount { bone: "hip".into(), expected: 2, found: 3 });
    let e = err_amc("1\r\nroot 0 0 0 0 0\r\nhip 1 2\r\n");
    assert_eq!((e.line, e.kind), (2, K::WrongValueCount { bone: "root".into(), expected: 6, found: 5 }));
}

#[test]
fn truncated_frame() {
    let e = err_amc("1\nroot 0 0 0 0 0 0\nhip 1 2\n2\nroot 0 0 0 0 0 0\n");
    assert_eq!((e.line, e.kind), (5, K::TruncatedFrame { frame: 2, missing: "hip".into() }));
    let e = err_amc("1\nroot 0 0 0 0 0 0\n2\nroot 0 0 0 0 0 0\nhip 1 2\n");
    assert_eq!((e.line, e.kind), (3, K::TruncatedFrame { frame: 1, missing: "hip".into() }));
}

#[test]
fn other_amc_errors() {
    let e = err_amc("root 0 0 0 0 0 0\n");
    assert_eq!(e.line, 1);
    let e = err_amc("1\nroot 0 0 0 0 0 0\nhip 1 2\nhip 1 2\n");
    assert_eq!((e.line, e.kind), (4, K::DuplicateBoneInFrame { bone: "hip".into(), frame: 1 }));
    let e = err_amc("1\nroot 0 0 0 0 0 inf\nhip 1 2\n");
    assert_eq!(e.line, 2);
    let e = parse_amc(b"1\nroot 0 0 0 0 0 0\nhip 1 \xff\n", &asf()).unwrap_err();
    assert_eq!((e.line, e.kind), (3, K::InvalidUtf8));
}

#[test]
#[ignore = "needs ../shared (CMU 09 and its truncated copies)"]
fn real_truncated_files() {
    let asf = parse_asf(&std::fs::read("../shared/acclaim/cmu/09/09-run.asf").unwrap()).unwrap();
    let mid_line = std::fs::read("../shared/acclaim/synthetic/09_06-run.truncated_midline.amc").unwrap();
    let e = parse_amc(&mid_line, &asf).unwrap_err();
    assert_eq!(e.line, 4209);
    assert!(matches!(e.kind, K::WrongValueCount { found: 1, .. }));
    let mid_frame = std::fs::read("../shared/acclaim/synthetic/09_06-run.truncated_midframe.amc").unwrap();
    let e = parse_amc(&mid_frame, &asf).unwrap_err();
    assert_eq!(e.line, 4214);
    assert!(matches!(e.kind, K::TruncatedFrame { frame: 141, .. }));
}

/// The mannequin's walk cut mid-line and mid-frame: the error names the line of the cut.
#[test]
fn truncated_mannequin_walk() {
    let asf = parse_asf(&std::fs::read("assets/mannequin/mannequin.asf").unwrap()).unwrap();
    let amc = std::fs::read_to_string("assets/mannequin/walk.amc").unwrap();
    let lines: Vec<&str> = amc.lines().collect();
    // Frame 3 starts at the line holding "3"; its `lfemur` line (three dofs) is cut after one value.
    let frame3 = lines.iter().position(|l| *l == "3").unwrap();
    let cut = frame3 + 2;
    assert!(lines[cut].starts_with("lfemur "));
    let two_values: Vec<&str> = lines[cut].split(' ').take(2).collect();
    let mid_line = format!("{}\n{}\n", lines[..cut].join("\n"), two_values.join(" "));
    let e = parse_amc(mid_line.as_bytes(), &asf).unwrap_err();
    assert_eq!(e.line, cut + 1);
    assert!(matches!(e.kind, K::WrongValueCount { found: 1, .. }), "{e}");
    // The file ends after that frame's fifth bone line.
    let mid_frame = format!("{}\n", lines[..frame3 + 6].join("\n"));
    let e = parse_amc(mid_frame.as_bytes(), &asf).unwrap_err();
    assert_eq!(e.line, frame3 + 6);
    assert!(matches!(e.kind, K::TruncatedFrame { frame: 3, .. }), "{e}");
}

#[test]
fn infinite_axis_orientation_position_and_direction_are_refused() {
    for (n, text, token) in [
        (18, "    axis inf 0 -20 XYZ", "inf"),
        (11, "  orientation 0 -inf 0", "-inf"),
        (10, "  position 0 0 inf", "inf"),
        (16, "    direction inf 1 0", "inf"),
    ] {
        let e = err_asf(n, text);
        assert_eq!((e.line, e.token.as_deref()), (n, Some(token)), "{text}");
        assert!(matches!(e.kind, K::BadNumber { .. }), "{text}: {e}");
    }
    let e = err_asf(18, "    axis nan 0 0 XYZ");
    assert_eq!((e.line, e.token.as_deref()), (18, Some("nan")));
    // Limits may still be infinite.
    assert!(asf_with(20, "    limits (-inf inf)").is_ok());
}

/// A length or root position past the coordinate limit is a number the reader takes, but
/// the model refuses it, naming the bone (two such would add to infinity in FK).
#[test]
fn a_length_past_the_coordinate_limit_is_refused_by_the_model() {
    use bevy_acclaim_ik::kinematics::{LoadOptions, SkeletonError};
    let load = |line, text| skeleton_from_asf(&asf_with(line, text).unwrap(), &LoadOptions::default());
    assert!(load(17, "    length 1e100").is_ok(), "the limit itself is taken");
    let e = load(17, "    length 1e200").unwrap_err();
    assert!(matches!(e, SkeletonError::BadValue { what: "direction or length", .. }), "{e}");
    assert!(e.to_string().contains("`hip`"), "{e}");
    let e = load(10, "  position 0 -1e200 0").unwrap_err();
    assert!(matches!(e, SkeletonError::BadValue { what: "offset", .. }), "{e}");
}

/// A bone named with digits (the ASF allows any name) is read as a bone where its line
/// carries values; a lone number is still a frame number, and one with values that no bone
/// is named is still refused with its line.
#[test]
fn bones_named_with_digits_are_not_frame_numbers() {
    let text = ASF.replace("name hip", "name 7").replace("root hip", "root 7").replace("hip knee", "7 knee");
    let asf = parse_asf(text.as_bytes()).unwrap();
    let amc = parse_amc(b"1\nroot 0 0 0 0 0 0\n7 10 20\n2\nroot 0 0 0 0 0 0\n7 30 40\n", &asf).unwrap();
    assert_eq!(amc.frame_numbers, vec![1, 2]);
    let (a, b) = (&amc.values[..amc.channels_per_frame], &amc.values[amc.channels_per_frame..]);
    assert_eq!((a[6..8].to_vec(), b[6..8].to_vec()), (vec![10.0, 20.0], vec![30.0, 40.0]));
    let e = parse_amc(b"1\nroot 0 0 0 0 0 0\n8 10 20\n", &asf).unwrap_err();
    assert_eq!(e.line, 3);
}
