//! An MJCF (MuJoCo XML) model of the bin-picking cell, written from the library's own model so
//! that the two cannot drift: an independent check of the collision model (`crates/python/
//! python/skill_babbling/examples/mujoco_bin_check.py`) and a MuJoCo plant.
//!
//! The robot becomes a chain of seven bodies with one hinge each. Body k carries joint k and
//! sits where the DH frame k − 1 is, so that its hinge turns about its own z axis; the fixed
//! part of DH row k, `Tz(dₖ) Tx(aₖ) Rx(αₖ)`, is the placement of body k + 1 in body k. Frame k
//! of [`Lwr4::frames`] is then at `(aₖ, 0, dₖ)` in body k (the sites `frame1`..`frame7`).
//!
//! The geometry is what [`Cell::collides`] checks: the capsules of [`Cell::capsules`] as capsule
//! geoms (each in the body in which both its ends are fixed), the bin's boxes as convex meshes of
//! their corners, the table and the ceiling as planes (a MuJoCo plane is a half-space, like the
//! library's). Not box geoms: MuJoCo's dedicated capsule–box collider (4.0.1) misses a capsule
//! whose axis passes through a thin box with both ends outside it (a forearm through a 1 cm
//! wall, 11 cm deep: 34 of 10⁶ random postures); capsule–mesh pairs go through its general
//! convex collider, which finds them. Every
//! geom has `contype = conaffinity = 0`, and the pairs the library checks are listed as explicit
//! `<pair>`s: each arm link against the table, the ceiling and every box; the base column
//! against the ceiling and the boxes (it stands on the table); no self-collision. Explicit pairs
//! also get around MuJoCo never colliding two geoms of the world body (the column and the
//! cell are both fixed). Masses and inertias are placeholders: the model is for kinematics and
//! contacts, not dynamics.

use std::fmt::Write;

use super::BinPicking;
use super::cell::Cell;
use super::kuka::{DH, DOF, JOINT_LIMITS, Lwr4, TOOL_LENGTH};

/// Names of the capsules of [`Cell::capsules`], in its order: base column, upper arm, forearm,
/// hand.
pub const CAPSULE_NAMES: [&str; 4] = ["column", "upper_arm", "forearm", "hand"];

/// Names of the geoms of [`Cell::boxes`], in its order (convex meshes `NAME_hull` of the corners).
pub const BOX_NAMES: [&str; 5] = [
    "bin_floor",
    "bin_wall_x_min",
    "bin_wall_x_max",
    "bin_wall_y_min",
    "bin_wall_y_max",
];

/// The body (1-based joint number) carrying each moving capsule: the upper arm ends at the
/// elbow (frame 3), fixed in body 3; the forearm at the wrist (frame 5), fixed in body 5; the
/// hand near the tool point, fixed in body 7. Their start points (shoulder, elbow, wrist) lie on
/// the hinge axes in between, so they are fixed in those bodies too (the tests check both).
const LINK_BODY: [usize; 3] = [3, 5, 7];

/// A rigid placement: translation and a rotation matrix (row-major).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Pose {
    pos: [f64; 3],
    rot: [[f64; 3]; 3],
}

impl Pose {
    const IDENTITY: Pose = Pose {
        pos: [0.0; 3],
        rot: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    };

    /// `self · other`.
    fn then(&self, other: &Pose) -> Pose {
        let mut rot = [[0.0; 3]; 3];
        for (r, row) in rot.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                *v = (0..3).map(|k| self.rot[r][k] * other.rot[k][c]).sum();
            }
        }
        Pose {
            pos: self.apply(other.pos),
            rot,
        }
    }

    /// The point `p` of this frame in the parent's coordinates.
    fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        std::array::from_fn(|r| self.pos[r] + (0..3).map(|k| self.rot[r][k] * p[k]).sum::<f64>())
    }

    /// The parent's point `p` in this frame's coordinates.
    fn local(&self, p: [f64; 3]) -> [f64; 3] {
        let d: [f64; 3] = std::array::from_fn(|k| p[k] - self.pos[k]);
        std::array::from_fn(|c| (0..3).map(|k| self.rot[k][c] * d[k]).sum::<f64>())
    }
}

/// Rotation by `angle` about the unit axis `axis` as a unit quaternion `(w, x, y, z)`.
fn axis_angle(axis: [f64; 3], angle: f64) -> [f64; 4] {
    let (s, c) = (0.5 * angle).sin_cos();
    [c, s * axis[0], s * axis[1], s * axis[2]]
}

/// The rotation matrix of a unit quaternion `(w, x, y, z)`, as MuJoCo computes it.
fn quat_rot([w, x, y, z]: [f64; 4]) -> [[f64; 3]; 3] {
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// A capsule geom by its axis end points (body coordinates) and radius, metres.
#[derive(Clone, Debug, PartialEq)]
struct CapsuleGeom {
    name: &'static str,
    from: [f64; 3],
    to: [f64; 3],
    radius: f64,
}

/// A moving body: its placement in the parent at zero joint angle, its hinge's range, and
/// what it carries.
#[derive(Clone, Debug, PartialEq)]
struct Link {
    pos: [f64; 3],
    quat: [f64; 4],
    range: (f64, f64),
    capsules: Vec<CapsuleGeom>,
    /// Named points of the body (frame origins, the tool point).
    sites: Vec<(String, [f64; 3])>,
}

/// Everything the XML states, as numbers: the tests compose it as MuJoCo would.
#[derive(Clone, Debug, PartialEq)]
struct Model {
    /// Body 1 first; each is the child of the one before.
    links: Vec<Link>,
    /// The base column, fixed in the world.
    column: CapsuleGeom,
    /// The shoulder (frame 0), fixed in the world.
    shoulder: [f64; 3],
    boxes: Vec<(&'static str, [f64; 3], [f64; 3])>,
    table_z: f64,
    ceiling_z: f64,
}

impl Model {
    fn new(robot: &Lwr4, cell: &Cell) -> Model {
        let mut links: Vec<Link> = (0..DOF)
            .map(|k| {
                // Body 1 is at the shoulder; body k + 1 at the fixed part of DH row k.
                let (pos, quat) = match k {
                    0 => (robot.base(), [1.0, 0.0, 0.0, 0.0]),
                    _ => {
                        let (d, a, alpha) = DH[k - 1];
                        ([a, 0.0, d], axis_angle([1.0, 0.0, 0.0], alpha))
                    }
                };
                let (d, a, _) = DH[k];
                Link {
                    pos,
                    quat,
                    range: JOINT_LIMITS[k],
                    capsules: Vec::new(),
                    sites: vec![(format!("frame{}", k + 1), [a, 0.0, d])],
                }
            })
            .collect();
        // The tool point: TOOL_LENGTH along frame 7's z axis, frame 7 being DH row 7's fixed
        // part in body 7.
        let (d, a, alpha) = DH[DOF - 1];
        let flange = Pose {
            pos: [a, 0.0, d],
            rot: quat_rot(axis_angle([1.0, 0.0, 0.0], alpha)),
        };
        links[DOF - 1]
            .sites
            .push(("tool".into(), flange.apply([0.0, 0.0, TOOL_LENGTH])));

        // The capsules as the library builds them at zero posture, moved into their bodies.
        let zero = [0.0; DOF];
        let frames = robot
            .frames(&zero)
            .expect("the zero posture has 7 finite joints");
        let capsules = cell.capsules(&frames);
        let poses = body_poses(&links, &zero);
        for (i, &body) in LINK_BODY.iter().enumerate() {
            let (a, b, radius) = capsules[i + 1];
            let pose = &poses[body - 1];
            links[body - 1].capsules.push(CapsuleGeom {
                name: CAPSULE_NAMES[i + 1],
                from: pose.local(a),
                to: pose.local(b),
                radius,
            });
        }
        let (a, b, radius) = capsules[0];
        let boxes = cell
            .boxes()
            .iter()
            .zip(BOX_NAMES)
            .map(|(bx, name)| {
                let centre = std::array::from_fn(|k| 0.5 * (bx.min[k] + bx.max[k]));
                let half = std::array::from_fn(|k| 0.5 * (bx.max[k] - bx.min[k]));
                (name, centre, half)
            })
            .collect();
        Model {
            links,
            column: CapsuleGeom {
                name: CAPSULE_NAMES[0],
                from: a,
                to: b,
                radius,
            },
            shoulder: robot.base(),
            boxes,
            table_z: cell.table_z,
            ceiling_z: cell.ceiling_z,
        }
    }

    /// The pairs the library checks (see the module doc), as geom names.
    fn pairs(&self) -> Vec<(&'static str, &'static str)> {
        let mut pairs = Vec::new();
        for link in &CAPSULE_NAMES[1..] {
            pairs.push((*link, "table"));
            pairs.push((*link, "ceiling"));
            pairs.extend(BOX_NAMES.iter().map(|b| (*link, *b)));
        }
        pairs.push((CAPSULE_NAMES[0], "ceiling"));
        pairs.extend(BOX_NAMES.iter().map(|b| (CAPSULE_NAMES[0], *b)));
        pairs
    }

    fn xml(&self) -> String {
        let mut s = String::new();
        // Writing to a String cannot fail.
        let w = &mut s;
        let _ = writeln!(
            w,
            "<!-- The bin-picking cell of skill-babbling (KUKA LWR 4, Reinhart 2017, Sect. 5.3),\n     \
             written by `skill-babbling export-mjcf bin-picking` from the library's model.\n     \
             Only the explicit pairs collide: those the library checks. Units: m, rad. -->"
        );
        let _ = writeln!(w, "<mujoco model=\"skill_babbling_bin_picking\">");
        let _ = writeln!(w, "  <compiler angle=\"radian\" autolimits=\"true\"/>");
        let _ = writeln!(w, "  <default>");
        let _ = writeln!(
            w,
            "    <geom contype=\"0\" conaffinity=\"0\" rgba=\"0.8 0.5 0.2 1\"/>"
        );
        let _ = writeln!(w, "  </default>");
        // The boxes as convex meshes of their 8 corners around their centres (MuJoCo stores
        // mesh vertices in single precision: half sizes of 0.005..0.16 m are exact to 1e-9 m).
        let _ = writeln!(w, "  <asset>");
        for (name, _, half) in &self.boxes {
            let corners: Vec<String> = (0..8)
                .map(|c| {
                    let sign = |bit: usize| if c >> bit & 1 == 1 { 1.0 } else { -1.0 };
                    vec3([sign(2) * half[0], sign(1) * half[1], sign(0) * half[2]])
                })
                .collect();
            let _ = writeln!(
                w,
                "    <mesh name=\"{name}_hull\" vertex=\"{}\"/>",
                corners.join("  ")
            );
        }
        let _ = writeln!(w, "  </asset>");
        let _ = writeln!(w, "  <worldbody>");
        let _ = writeln!(w, "    <light pos=\"0 0 3\" dir=\"0 0 -1\"/>");
        let _ = writeln!(
            w,
            "    <geom name=\"table\" type=\"plane\" pos=\"0 0 {}\" size=\"0 0 0.1\" rgba=\"0.6 0.6 0.6 1\"/>",
            num(self.table_z)
        );
        // Turned half a turn about x, so that its normal points down and the solid side is up.
        let _ = writeln!(
            w,
            "    <geom name=\"ceiling\" type=\"plane\" pos=\"0 0 {}\" quat=\"0 1 0 0\" size=\"1 1 0.1\" rgba=\"0.6 0.6 0.9 0.2\"/>",
            num(self.ceiling_z)
        );
        for (name, centre, _) in &self.boxes {
            let _ = writeln!(
                w,
                "    <geom name=\"{name}\" type=\"mesh\" mesh=\"{name}_hull\" pos=\"{}\" rgba=\"0.3 0.5 0.8 1\"/>",
                vec3(*centre)
            );
        }
        capsule_xml(w, 4, &self.column);
        let _ = writeln!(
            w,
            "    <site name=\"frame0\" pos=\"{}\" size=\"0.01\"/>",
            vec3(self.shoulder)
        );
        for (k, link) in self.links.iter().enumerate() {
            let pad = " ".repeat(4 + 2 * k);
            let _ = writeln!(
                w,
                "{pad}<body name=\"link{}\" pos=\"{}\" quat=\"{}\">",
                k + 1,
                vec3(link.pos),
                link.quat.map(num).join(" ")
            );
            let _ = writeln!(
                w,
                "{pad}  <inertial pos=\"0 0 0\" mass=\"1\" diaginertia=\"0.01 0.01 0.01\"/>"
            );
            let _ = writeln!(
                w,
                "{pad}  <joint name=\"joint{}\" type=\"hinge\" axis=\"0 0 1\" range=\"{} {}\"/>",
                k + 1,
                num(link.range.0),
                num(link.range.1)
            );
            for c in &link.capsules {
                capsule_xml(w, 6 + 2 * k, c);
            }
            for (name, p) in &link.sites {
                let _ = writeln!(
                    w,
                    "{pad}  <site name=\"{name}\" pos=\"{}\" size=\"0.01\"/>",
                    vec3(*p)
                );
            }
        }
        for k in (0..self.links.len()).rev() {
            let _ = writeln!(w, "{}</body>", " ".repeat(4 + 2 * k));
        }
        let _ = writeln!(w, "  </worldbody>");
        let _ = writeln!(w, "  <contact>");
        for (a, b) in self.pairs() {
            let _ = writeln!(w, "    <pair geom1=\"{a}\" geom2=\"{b}\"/>");
        }
        let _ = writeln!(w, "  </contact>");
        let _ = writeln!(w, "</mujoco>");
        s
    }
}

fn capsule_xml(w: &mut String, indent: usize, c: &CapsuleGeom) {
    let _ = writeln!(
        w,
        "{}<geom name=\"{}\" type=\"capsule\" fromto=\"{} {}\" size=\"{}\"/>",
        " ".repeat(indent),
        c.name,
        vec3(c.from),
        vec3(c.to),
        num(c.radius)
    );
}

/// A number in its shortest round-trip form; rounding residues below 1e-12 m (e.g. cos(π/2)
/// ≈ 6e-17 from a rotation) are written as 0, which changes no position by more than that.
fn num(v: f64) -> String {
    if v.abs() < 1e-12 {
        "0".into()
    } else {
        format!("{v}")
    }
}

fn vec3(v: [f64; 3]) -> String {
    v.map(num).join(" ")
}

/// World placements of the bodies at joint angles `q`, as MuJoCo composes them: parent · (pos,
/// quat) · Rz(qₖ).
fn body_poses(links: &[Link], q: &[f64; DOF]) -> Vec<Pose> {
    let mut pose = Pose::IDENTITY;
    links
        .iter()
        .zip(q)
        .map(|(link, &angle)| {
            let place = Pose {
                pos: link.pos,
                rot: quat_rot(link.quat),
            };
            let turn = Pose {
                pos: [0.0; 3],
                rot: quat_rot(axis_angle([0.0, 0.0, 1.0], angle)),
            };
            pose = pose.then(&place).then(&turn);
            pose
        })
        .collect()
}

/// The MJCF model of `robot` in `cell`: bodies `link1`..`link7` with hinges `joint1`..`joint7`
/// (ranges [`JOINT_LIMITS`], radians), capsule geoms `column`, `upper_arm`, `forearm`, `hand`
/// (radii of [`Cell::arm`], metres), the boxes as convex mesh geoms [`BOX_NAMES`], planes `table`
/// and `ceiling`,
/// sites `frame0`..`frame7` and `tool` at the points of [`Lwr4::frames`], and the contact pairs
/// of [`Cell::collides`] (see the module doc).
pub fn mjcf_of(robot: &Lwr4, cell: &Cell) -> String {
    Model::new(robot, cell).xml()
}

/// The MJCF model of the task's robot in its cell (see [`mjcf_of`]).
pub fn mjcf(task: &BinPicking) -> String {
    mjcf_of(task.robot(), task.cell())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tasks::bin_picking::kuka::{FRAME_COUNT, SHOULDER_HEIGHT};
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn setup() -> (Lwr4, Cell) {
        (Lwr4::in_cell(SHOULDER_HEIGHT).unwrap(), Cell::paper())
    }

    /// Tag names in document order with their kind, failing on anything not well-formed:
    /// unbalanced or crossed tags, unterminated tags, comments or attribute values.
    fn check_well_formed(xml: &str) -> Result<Vec<String>, String> {
        let mut stack: Vec<String> = Vec::new();
        let mut opened = Vec::new();
        let mut rest = xml;
        let mut roots = 0;
        while let Some(start) = rest.find('<') {
            if !rest[..start].trim().is_empty() && stack.is_empty() {
                return Err(format!("text outside the root: {:?}", &rest[..start]));
            }
            rest = &rest[start..];
            if let Some(body) = rest.strip_prefix("<!--") {
                let end = body.find("-->").ok_or("unterminated comment")?;
                if body[..end].contains("--") {
                    return Err("`--` inside a comment".into());
                }
                rest = &body[end + 3..];
                continue;
            }
            // A '>' inside a quoted attribute value does not end the tag.
            let mut quote = None;
            let end = rest
                .char_indices()
                .find(|&(_, c)| match (quote, c) {
                    (None, '"' | '\'') => {
                        quote = Some(c);
                        false
                    }
                    (Some(q), c) if c == q => {
                        quote = None;
                        false
                    }
                    (None, '>') => true,
                    _ => false,
                })
                .map(|(i, _)| i)
                .ok_or("unterminated tag")?;
            let tag = &rest[1..end];
            rest = &rest[end + 1..];
            if let Some(name) = tag.strip_prefix('/') {
                let top = stack
                    .pop()
                    .ok_or(format!("</{name}> without an opening tag"))?;
                if top != name.trim() {
                    return Err(format!("<{top}> closed by </{name}>"));
                }
                continue;
            }
            let name: String = tag
                .chars()
                .take_while(|c| !c.is_whitespace() && *c != '/')
                .collect();
            if name.is_empty() || !tag.matches('"').count().is_multiple_of(2) {
                return Err(format!("malformed tag <{tag}>"));
            }
            if stack.is_empty() {
                roots += 1;
            }
            opened.push(name.clone());
            if !tag.ends_with('/') {
                stack.push(name);
            }
        }
        if !stack.is_empty() {
            return Err(format!("unclosed {stack:?}"));
        }
        if roots != 1 || !rest.trim().is_empty() {
            return Err(format!("{roots} root elements, trailing {rest:?}"));
        }
        Ok(opened)
    }

    /// The values of attribute `name` of every `<tag ...>` element.
    fn attributes<'a>(xml: &'a str, tag: &str, name: &str) -> Vec<&'a str> {
        xml.split('<')
            .filter(|t| t.starts_with(&format!("{tag} ")))
            .filter_map(|t| {
                let key = format!(" {name}=\"");
                let at = t.find(&key)? + key.len();
                Some(&t[at..at + t[at..].find('"')?])
            })
            .collect()
    }

    #[test]
    fn mjcf_is_well_formed_with_the_library_bodies_and_ranges() {
        let (robot, cell) = setup();
        let xml = mjcf_of(&robot, &cell);
        let tags = check_well_formed(&xml).unwrap_or_else(|e| panic!("{e}\n{xml}"));
        assert_eq!(tags[0], "mujoco");
        assert_eq!(tags.iter().filter(|t| *t == "body").count(), DOF);
        let ranges = attributes(&xml, "joint", "range");
        assert_eq!(ranges.len(), DOF);
        for (r, (lo, hi)) in ranges.iter().zip(JOINT_LIMITS) {
            let v: Vec<f64> = r.split(' ').map(|x| x.parse().unwrap()).collect();
            // Shortest round-trip formatting: the parsed limits are the library's, bit for bit.
            assert_eq!(v, vec![lo, hi]);
        }
        let names = attributes(&xml, "geom", "name");
        for n in CAPSULE_NAMES.iter().chain(&BOX_NAMES) {
            assert_eq!(names.iter().filter(|g| *g == n).count(), 1, "{n}");
        }
        assert_eq!(
            tags.iter().filter(|t| *t == "mesh").count(),
            BOX_NAMES.len()
        );
        for v in attributes(&xml, "mesh", "vertex") {
            assert_eq!(v.split_whitespace().count(), 24);
        }
        // 3 links × (table, ceiling, 5 boxes) and the column × (ceiling, 5 boxes).
        assert_eq!(attributes(&xml, "pair", "geom1").len(), 3 * 7 + 6);
        // The same through the task.
        let task = BinPicking::paper(&crate::dmp::DmpParams::default()).unwrap();
        assert_eq!(mjcf(&task), xml);
        // The checker itself rejects broken XML.
        assert!(check_well_formed("<a><b></a></b>").is_err());
        assert!(check_well_formed("<a><b/>").is_err());
        assert!(check_well_formed("<a x=\"1></a>").is_err());
    }

    /// The bodies, sites and capsules composed as MuJoCo composes them land on the library's
    /// frames and capsules for any posture: the model cannot drift from the library's.
    #[test]
    fn mjcf_model_matches_library_frames_and_capsules() {
        let (robot, cell) = setup();
        let model = Model::new(&robot, &cell);
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        let mut worst: f64 = 0.0;
        for _ in 0..500 {
            let q: [f64; DOF] =
                std::array::from_fn(|i| rng.random_range(JOINT_LIMITS[i].0..JOINT_LIMITS[i].1));
            let frames = robot.frames(&q).unwrap();
            let capsules = cell.capsules(&frames);
            let poses = body_poses(&model.links, &q);
            let mut close = |a: [f64; 3], b: [f64; 3]| {
                let d = (0..3).map(|k| (a[k] - b[k]).abs()).fold(0.0, f64::max);
                worst = worst.max(d);
            };
            close(model.shoulder, frames[0]);
            for (k, (link, pose)) in model.links.iter().zip(&poses).enumerate() {
                close(pose.apply(link.sites[0].1), frames[k + 1]);
            }
            let last = &model.links[DOF - 1];
            close(
                poses[DOF - 1].apply(last.sites[1].1),
                frames[FRAME_COUNT - 1],
            );
            close(model.column.from, capsules[0].0);
            close(model.column.to, capsules[0].1);
            assert_eq!(model.column.radius, capsules[0].2);
            for (i, &body) in LINK_BODY.iter().enumerate() {
                let geom = &model.links[body - 1].capsules[0];
                let (a, b, r) = capsules[i + 1];
                close(poses[body - 1].apply(geom.from), a);
                close(poses[body - 1].apply(geom.to), b);
                assert_eq!(geom.radius, r);
            }
        }
        assert!(worst < 1e-12, "largest deviation {worst:e} m");
        // The radii are the library's.
        let arm = cell.arm;
        assert_eq!(model.column.radius, arm.base_column);
        let radii: Vec<f64> = LINK_BODY
            .iter()
            .map(|&b| model.links[b - 1].capsules[0].radius)
            .collect();
        assert_eq!(radii, vec![arm.upper_arm, arm.forearm, arm.hand]);
        // The boxes are the library's.
        for ((_, c, h), b) in model.boxes.iter().zip(cell.boxes()) {
            for k in 0..3 {
                assert!((c[k] - h[k] - b.min[k]).abs() < 1e-15);
                assert!((c[k] + h[k] - b.max[k]).abs() < 1e-15);
            }
        }
    }
}
