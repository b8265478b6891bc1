//! A small skeleton and motion of the project's own that use every part of the Acclaim
//! spec the reader handles: radians, a root `order` in mixed case, `tx ty tz l` dofs, infinite
//! and multi-line limits, `bodymass`/`cofmass`, a zero and an un-normalised `direction`,
//! a `:skin` section, a child-first hierarchy, tabs, comments, CRLF and LF mixed, AMC bone
//! lines in any order and three-digit exponents. Seeds for the fuzzers and for the tests.

/// The skeleton, `features.asf`.
pub const ASF: &str = "# bevy_acclaim_ik features skeleton: every part of the spec the reader handles.\r
:version 1.10\r
:name features\r
:units\r
\tmass kg\r
\tlength m\r
\tangle rad\r
:documentation\r
  Radians, translation and length dofs, infinite and multi-line limits.\r
:root\r
  axis zyx\r
  order rz RY rx TX ty TZ\r
  position 0.1 0.9 -0.2\r
  orientation 0.05 0.1 0.0\r
:bonedata\r
  begin\r
    id 1\r
    name waist\r
    direction 0 2 0\r
    length 0.3\r
    axis 0.1 0.2 0.3 ZYX\r
    bodymass 10.0\r
    cofmass 0.15\r
    dof rx ry rz tx ty tz l\r
    limits (-inf inf)\r
\t   (-1.0 1.0)\r
           (-0.5 0.5)\r
           (-0.1 0.1) (-0.1 0.1)\r
           (-0.1 0.1)\r
           (0 0.2)\r
  end\r
  begin\r
    id 2\r
    name neck\r
    direction 0 0 0\r
    length 0\r
    axis 0 0 0 XYZ\r
  end\r
  begin\r
    id 3\r
    name arm\n    direction 1 0 0\n    length 0.5\n    axis 0 0.7 0 YXZ\n    dof rz rx\n    limits (-1.5 1.5)\n           (-0.5 2.0)\n  end\n:skin\n  features.obj\n:hierarchy\n  begin\n    waist neck arm\n    root waist\n  end\n";

/// Two frames of motion, `features.amc`.
pub const AMC: &str = "# bevy_acclaim_ik features motion\r
:FULLY-SPECIFIED\r
:RADIANS\r
1\r
root 0.01 0.02 0.03 0.1 0.2 0.3\r
waist 0.1 0.2 0.3 0.01 0.02 0.03 0.1\r
arm 0.5 0.25\n2\narm 1e-016 -0.5\nwaist -0.1 0.0 0.2 0.0 -0.05 0.0 0.05\nroot 0.02 0.0 -0.03 0.1 0.25 0.35\n";
