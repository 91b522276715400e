//! The URDF build of a [`Model`]: the chain from the root, the roles of its joints (actual,
//! fictitious, fixed), fixed-joint folding by the parallel-axis theorem, the coordinates
//! `[q; delta]` of eq. (2.1), and the physical checks of masses and inertia tensors.

use crate::builder::{MAX_LINK_MASS, MassProps, nonneg};
use crate::*;
use nalgebra::Rotation3;
use std::collections::BTreeMap;

/// A rigid transform `(R, p)`: maps child coordinates `x` to `R x + p`.
#[derive(Clone, Copy, Debug)]
struct Iso {
    r: Matrix3<f64>,
    p: Vector3<f64>,
}

impl Iso {
    fn identity() -> Iso {
        Iso { r: Matrix3::identity(), p: Vector3::zeros() }
    }
    fn from_pose(pose: &urdf_rs::Pose) -> Iso {
        let [roll, pitch, yaw] = pose.rpy.0;
        Iso { r: *Rotation3::from_euler_angles(roll, pitch, yaw).matrix(), p: Vector3::from(pose.xyz.0) }
    }
    fn then(&self, child: &Iso) -> Iso {
        Iso { r: self.r * child.r, p: self.p + self.r * child.p }
    }
}

impl MassProps {
    /// Mass properties of a URDF link expressed in a frame where the link frame is `t`.
    fn of_link(link: &urdf_rs::Link, t: &Iso) -> MassProps {
        let i = &link.inertial;
        let frame = t.then(&Iso::from_pose(&i.origin));
        let I = i.inertia.clone();
        #[rustfmt::skip]
        let I_local = Matrix3::new(
            I.ixx, I.ixy, I.ixz,
            I.ixy, I.iyy, I.iyz,
            I.ixz, I.iyz, I.izz,
        );
        MassProps { mass: i.mass.value, com: frame.p, inertia: frame.r * I_local * frame.r.transpose() }
    }
}

/// Every number read from the URDF and the description is finite and in its physical range, and
/// URDF names are unique.
fn check_numbers(desc: &ModelDescription, robot: &urdf_rs::Robot, sources: Sources<'_>) -> Result<(), ModelError> {
    let (u, r) = (sources.urdf.to_string(), sources.ron.to_string());
    let bad = |file: &str, element: String, field: &str, value: f64, reason: &'static str| {
        Err(ModelError::BadNumber { file: file.to_string(), element, field: field.into(), value, reason })
    };
    let mut seen = std::collections::BTreeSet::new();
    for j in &robot.joints {
        if !seen.insert(j.name.as_str()) {
            return Err(ModelError::DuplicateName { file: u, kind: "joint", name: j.name.clone() });
        }
        for (field, vals) in [("origin xyz", j.origin.xyz.0), ("origin rpy", j.origin.rpy.0), ("axis", j.axis.xyz.0)] {
            if let Some(v) = vals.iter().find(|v| !v.is_finite()) {
                return bad(&u, format!("joint `{}`", j.name), field, *v, "must be finite");
            }
        }
        if let Some(d) = &j.dynamics
            && !(d.damping.is_finite() && d.damping >= 0.0)
        {
            return bad(&u, format!("joint `{}`", j.name), "dynamics damping", d.damping, "must be finite and >= 0");
        }
    }
    let mut seen = std::collections::BTreeSet::new();
    for l in &robot.links {
        if !seen.insert(l.name.as_str()) {
            return Err(ModelError::DuplicateName { file: u, kind: "link", name: l.name.clone() });
        }
        let i = &l.inertial;
        for (field, vals) in [("inertial origin xyz", i.origin.xyz.0), ("inertial origin rpy", i.origin.rpy.0)] {
            if let Some(v) = vals.iter().find(|v| !v.is_finite()) {
                return bad(&u, format!("link `{}`", l.name), field, *v, "must be finite");
            }
        }
        if i.mass.value > MAX_LINK_MASS {
            return bad(&u, format!("link `{}`", l.name), "mass", i.mass.value, "is beyond 1e6 kg: not a robot link");
        }
    }
    let (ox, oy, oz) = desc.end_point.offset;
    if let Some(v) = [ox, oy, oz].iter().find(|v| !v.is_finite()) {
        return bad(&r, "end_point".into(), "offset", *v, "must be finite");
    }
    let (gx, gy, gz) = desc.gravity;
    if let Some(v) = [gx, gy, gz].iter().find(|v| !v.is_finite()) {
        return bad(&r, "model".into(), "gravity", *v, "must be finite");
    }
    // Actuator reflected inertia and damping are checked where they are read (NegativeParameter).
    for f in &desc.fictitious {
        if !(f.damping.is_finite() && f.damping >= 0.0) {
            return bad(&r, format!("fictitious joint `{}`", f.joint), "damping", f.damping, "must be finite and >= 0");
        }
    }
    Ok(())
}

/// The URDF's links by name.
type Links<'a> = BTreeMap<&'a str, &'a urdf_rs::Link>;

/// Builds the model in named phases, each a function below, in the order their errors are
/// reported: the numbers, the joint kinds, the tree and its chain, the joints' roles, the mimics
/// and side branches, the links' inertias, the folding into bodies, the coordinates and their
/// parameters, and the end point.
pub(crate) fn build(
    desc: &ModelDescription,
    robot: &urdf_rs::Robot,
    sources: Sources<'_>,
) -> Result<Model, ModelError> {
    let links: Links<'_> = robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
    check_numbers(desc, robot, sources)?;
    check_joint_kinds(robot, &links, sources)?;
    let tree = Tree::of(desc, robot, &links, sources)?;
    let roles = Roles::of(desc, robot, &links, sources)?;
    check_mimics(robot, &tree, &roles)?;
    check_side_branches(robot, &tree, &roles)?;
    check_link_inertias(desc, robot)?;
    let Folded { bodies, link_frame, folded } = fold(&links, &tree, &roles)?;
    check_bodies(desc, sources, &roles, &bodies)?;
    let (coords, params) = coordinates(&bodies, &roles)?;
    let end_point = end_point(desc, &link_frame)?;
    let (gx, gy, gz) = desc.gravity;
    let gravity = Vector3::new(gx, gy, gz);
    if gravity.iter().any(|g| !g.is_finite()) {
        return Err(ModelError::NegativeParameter { joint: "<model>".into(), field: "gravity", value: f64::NAN });
    }
    let bodies = bodies
        .into_iter()
        .enumerate()
        .map(|(i, b)| Body {
            joint: b.joint,
            link: b.link,
            kind: b.kind,
            coord_kind: if b.fictitious { CoordKind::Fictitious } else { CoordKind::Actual },
            coord: coords.coord_of_body[i],
            origin_rot: b.origin.r,
            origin_pos: b.origin.p,
            axis: b.axis,
            mass: b.props.mass,
            com: b.props.com,
            inertia_com: b.props.inertia,
        })
        .collect();
    let Params { armature, damping, stiffness, spring_damping } = params;
    Ok(Model {
        name: desc.name.clone(),
        bodies,
        coords,
        end_point,
        task_space: desc.task_space,
        gravity,
        armature,
        damping,
        stiffness,
        spring_damping,
        folded,
        beams: Vec::new(),
        urdf_ignored: Vec::new(),
        locked: desc
            .locked
            .iter()
            .map(|l| Locked {
                joint: l.joint.clone(),
                position: l.position,
                on_chain: tree.on_chain.contains(l.joint.as_str()),
            })
            .collect(),
    })
}

/// Every joint is of a supported kind and names links the URDF defines.
fn check_joint_kinds(robot: &urdf_rs::Robot, links: &Links<'_>, sources: Sources<'_>) -> Result<(), ModelError> {
    use urdf_rs::JointType;
    for j in &robot.joints {
        match j.joint_type {
            JointType::Revolute | JointType::Continuous | JointType::Prismatic | JointType::Fixed => {}
            ref other => {
                return Err(ModelError::UnsupportedJoint {
                    joint: j.name.clone(),
                    kind: format!("{other:?}").to_lowercase(),
                });
            }
        }
        for l in [&j.parent.link, &j.child.link] {
            if !links.contains_key(l.as_str()) {
                return Err(ModelError::Urdf {
                    file: sources.urdf.to_string(),
                    msg: format!("joint `{}` refers to link `{l}`, which is not defined", j.name),
                });
            }
        }
    }
    Ok(())
}

/// The URDF's tree (one root, every link hanging from it) and the chain from the root to the
/// end-point link; a tree's other branches hang on the chain.
struct Tree<'a> {
    root: &'a str,
    children: BTreeMap<&'a str, Vec<&'a urdf_rs::Joint>>,
    parent_joint: BTreeMap<&'a str, &'a urdf_rs::Joint>,
    chain: Vec<&'a urdf_rs::Joint>,
    on_chain: std::collections::BTreeSet<&'a str>,
}

impl<'a> Tree<'a> {
    fn of(
        desc: &ModelDescription,
        robot: &'a urdf_rs::Robot,
        links: &Links<'_>,
        sources: Sources<'_>,
    ) -> Result<Tree<'a>, ModelError> {
        let mut parents: BTreeMap<&str, usize> = BTreeMap::new();
        let mut children: BTreeMap<&str, Vec<&urdf_rs::Joint>> = BTreeMap::new();
        for j in &robot.joints {
            *parents.entry(j.child.link.as_str()).or_default() += 1;
            children.entry(j.parent.link.as_str()).or_default().push(j);
        }
        for (l, &c) in &parents {
            if c > 1 {
                return Err(ModelError::ClosedChain { link: l.to_string(), parents: c });
            }
        }
        let roots: Vec<&str> =
            robot.links.iter().map(|l| l.name.as_str()).filter(|l| !parents.contains_key(l)).collect();
        if robot.links.is_empty() {
            return Err(ModelError::Urdf {
                file: sources.urdf.to_string(),
                msg: "no <link> elements: this is not a robot description".into(),
            });
        }
        if roots.is_empty() {
            let link = robot.links.first().map(|l| l.name.clone()).unwrap_or_default();
            return Err(ModelError::ClosedChain { link, parents: 1 });
        }
        if roots.len() > 1 {
            return Err(ModelError::MultipleRoots { count: roots.len(), names: roots.join(", ") });
        }
        // Every link must hang from the root: with at most one parent each, a link that does not is
        // on a loop of its own (a closed chain).
        let mut seen: std::collections::BTreeSet<&str> = std::collections::BTreeSet::new();
        let mut stack = vec![roots[0]];
        while let Some(l) = stack.pop() {
            if seen.insert(l)
                && let Some(js) = children.get(l)
            {
                stack.extend(js.iter().map(|j| j.child.link.as_str()));
            }
        }
        if let Some(l) = robot.links.iter().find(|l| !seen.contains(l.name.as_str())) {
            return Err(ModelError::ClosedChain { link: l.name.clone(), parents: 1 });
        }
        if !links.contains_key(desc.end_point.link.as_str()) {
            return Err(ModelError::UnknownLink { file: sources.ron.to_string(), link: desc.end_point.link.clone() });
        }
        let parent_joint: BTreeMap<&str, &urdf_rs::Joint> =
            robot.joints.iter().map(|j| (j.child.link.as_str(), j)).collect();
        let mut chain: Vec<&urdf_rs::Joint> = Vec::new();
        let mut cur = desc.end_point.link.as_str();
        while let Some(j) = parent_joint.get(cur) {
            chain.push(j);
            cur = j.parent.link.as_str();
            if chain.len() > robot.joints.len() {
                return Err(ModelError::ClosedChain { link: cur.to_string(), parents: 1 });
            }
        }
        chain.reverse();
        let on_chain = chain.iter().map(|j| j.name.as_str()).collect();
        Ok(Tree { root: roots[0], children, parent_joint, chain, on_chain })
    }
}

/// The roles the description gives the URDF's joints: fictitious (with their springs), actuated
/// (with their drives) and locked (at their positions).
struct Roles<'a> {
    fict: BTreeMap<&'a str, &'a FictitiousJoint>,
    acts: BTreeMap<&'a str, &'a Actuator>,
    locked: BTreeMap<&'a str, f64>,
}

impl<'a> Roles<'a> {
    fn of(
        desc: &'a ModelDescription,
        robot: &urdf_rs::Robot,
        links: &Links<'_>,
        sources: Sources<'_>,
    ) -> Result<Roles<'a>, ModelError> {
        use urdf_rs::JointType;
        let urdf_joint = |name: &str| robot.joints.iter().find(|j| j.name == name);
        let mut fict: BTreeMap<&str, &FictitiousJoint> = BTreeMap::new();
        for f in &desc.fictitious {
            let Some(j) = urdf_joint(&f.joint) else {
                return Err(ModelError::UnknownJoint { file: sources.ron.to_string(), joint: f.joint.clone() });
            };
            if j.joint_type == JointType::Fixed {
                return Err(ModelError::BadJointRole {
                    file: sources.ron.to_string(),
                    joint: f.joint.clone(),
                    reason: "a fictitious joint must be revolute, continuous or prismatic, not fixed".into(),
                });
            }
            if !(f.stiffness.is_finite() && f.stiffness > 0.0) {
                return Err(ModelError::NegativeStiffness { joint: f.joint.clone(), value: f.stiffness });
            }
            nonneg(&f.joint, "damping", f.damping)?;
            if fict.insert(f.joint.as_str(), f).is_some() {
                return Err(ModelError::BadJointRole {
                    file: sources.ron.to_string(),
                    joint: f.joint.clone(),
                    reason: "listed twice as fictitious".into(),
                });
            }
        }
        let mut acts: BTreeMap<&str, &Actuator> = BTreeMap::new();
        for a in &desc.actuators {
            let Some(j) = urdf_joint(&a.joint) else {
                return Err(ModelError::UnknownJoint { file: sources.ron.to_string(), joint: a.joint.clone() });
            };
            let reason = if j.joint_type == JointType::Fixed {
                Some("an actuator cannot drive a fixed joint")
            } else if fict.contains_key(a.joint.as_str()) {
                Some("a joint cannot be both fictitious and actuated")
            } else if acts.contains_key(a.joint.as_str()) {
                Some("listed twice as an actuator")
            } else {
                None
            };
            if let Some(reason) = reason {
                return Err(ModelError::BadJointRole {
                    file: sources.ron.to_string(),
                    joint: a.joint.clone(),
                    reason: reason.into(),
                });
            }
            nonneg(&a.joint, "reflected_inertia", a.reflected_inertia)?;
            if let Some(d) = a.damping {
                nonneg(&a.joint, "damping", d)?;
            }
            acts.insert(a.joint.as_str(), a);
        }
        for l in desc.massless_links.iter().chain(&desc.unchecked_inertia_links) {
            if !links.contains_key(l.as_str()) {
                return Err(ModelError::UnknownLink { file: sources.ron.to_string(), link: l.clone() });
            }
        }
        // Locked joints: moving joints held at a position within their limits.
        let mut locked: BTreeMap<&str, f64> = BTreeMap::new();
        for l in &desc.locked {
            let bad =
                |reason: String| ModelError::BadLock { file: sources.ron.to_string(), joint: l.joint.clone(), reason };
            let Some(j) = urdf_joint(&l.joint) else {
                return Err(bad("no such joint in the URDF".into()));
            };
            if j.joint_type == JointType::Fixed {
                return Err(bad("it is a fixed joint already".into()));
            }
            if !l.position.is_finite() {
                return Err(bad(format!("position {} must be finite", l.position)));
            }
            if j.joint_type != JointType::Continuous {
                let (lo, hi) = (j.limit.lower, j.limit.upper);
                if hi > lo && !(l.position >= lo && l.position <= hi) {
                    return Err(bad(format!("position {} is outside the joint's limits [{lo}, {hi}]", l.position)));
                }
            }
            if fict.contains_key(l.joint.as_str()) || acts.contains_key(l.joint.as_str()) {
                return Err(bad("a locked joint cannot also be fictitious or actuated".into()));
            }
            if locked.insert(l.joint.as_str(), l.position).is_some() {
                return Err(bad("listed twice".into()));
            }
        }
        Ok(Roles { fict, acts, locked })
    }

    /// Whether the joint is fixed in the URDF or locked by the description.
    fn fixed_like(&self, j: &urdf_rs::Joint) -> bool {
        j.joint_type == urdf_rs::JointType::Fixed || self.locked.contains_key(j.name.as_str())
    }

    /// The transform of a fixed or locked joint: its origin, then its motion at the locked position.
    fn joint_iso(&self, j: &urdf_rs::Joint) -> Iso {
        use urdf_rs::JointType;
        let origin = Iso::from_pose(&j.origin);
        match (j.joint_type.clone(), self.locked.get(j.name.as_str())) {
            (JointType::Fixed, _) | (_, None) => origin,
            (JointType::Prismatic, Some(&x)) => {
                let a = Vector3::from(j.axis.xyz.0).normalize();
                origin.then(&Iso { r: Matrix3::identity(), p: a * x })
            }
            (_, Some(&th)) => {
                let a = nalgebra::Unit::new_normalize(Vector3::from(j.axis.xyz.0));
                origin.then(&Iso { r: *Rotation3::from_axis_angle(&a, th).matrix(), p: Vector3::zeros() })
            }
        }
    }
}

/// A moving chain joint may not mimic (unless locked), and a moving side joint may not mimic a
/// moving chain joint: it would move with a coordinate while the loader holds it rigid (the end
/// point was put below a gripper's leading finger joint).
fn check_mimics(robot: &urdf_rs::Robot, tree: &Tree<'_>, roles: &Roles<'_>) -> Result<(), ModelError> {
    use urdf_rs::JointType;
    for j in &tree.chain {
        if j.mimic.is_some() && j.joint_type != JointType::Fixed && !roles.locked.contains_key(j.name.as_str()) {
            return Err(ModelError::MimicOnChain { joint: j.name.clone() });
        }
    }
    for j in &robot.joints {
        if let Some(mimic) = &j.mimic
            && !tree.on_chain.contains(j.name.as_str())
            && j.joint_type != JointType::Fixed
            && let Some(leader) = tree.chain.iter().find(|c| c.name == mimic.joint)
            && leader.joint_type != JointType::Fixed
            && !roles.locked.contains_key(leader.name.as_str())
        {
            return Err(ModelError::MimicOfChainJoint { joint: j.name.clone(), leader: leader.name.clone() });
        }
    }
    Ok(())
}

/// Every joint off the chain must be fixed or locked (its subtree is folded).
fn check_side_branches(robot: &urdf_rs::Robot, tree: &Tree<'_>, roles: &Roles<'_>) -> Result<(), ModelError> {
    let moving_side = |k: &urdf_rs::Joint| !tree.on_chain.contains(k.name.as_str()) && !roles.fixed_like(k);
    if let Some(j) = robot.joints.iter().find(|j| moving_side(j)) {
        // The chain link it hangs on, for the message.
        let mut l = j.parent.link.as_str();
        while let Some(p) = tree.parent_joint.get(l) {
            if tree.on_chain.contains(p.name.as_str()) || tree.chain.iter().any(|c| c.child.link == l) {
                break;
            }
            l = p.parent.link.as_str();
        }
        let moving: Vec<String> =
            robot.joints.iter().filter(|k| moving_side(k)).map(|k| format!("`{}`", k.name)).collect();
        return Err(ModelError::MovingBranch { link: l.to_string(), joints: moving.join(", "), first: j.name.clone() });
    }
    Ok(())
}

/// Every link's own inertia is physical and its mass >= 0.
fn check_link_inertias(desc: &ModelDescription, robot: &urdf_rs::Robot) -> Result<(), ModelError> {
    for l in &robot.links {
        let m = l.inertial.mass.value;
        if !(m.is_finite() && m >= 0.0) {
            return Err(ModelError::NonPositiveMass { link: l.name.clone(), mass: m });
        }
        let MassProps { inertia, .. } = MassProps::of_link(l, &Iso::identity());
        // A link without <inertial> (a frame: base, tool0, a sensor) has zero mass and inertia.
        let frame_only = m == 0.0 && inertia.iter().all(|v| *v == 0.0);
        let exempt =
            frame_only || desc.massless_links.contains(&l.name) || desc.unchecked_inertia_links.contains(&l.name);
        check_inertia(&l.name, &inertia, exempt)?;
    }
    Ok(())
}

/// A body before its coordinate is assigned: one per moving chain joint.
struct Pending {
    joint: String,
    link: String,
    kind: JointKind,
    fictitious: bool,
    origin: Iso,
    axis: Vector3<f64>,
    props: MassProps,
    damping_urdf: f64,
}

/// The chain folded into bodies.
struct Folded<'a> {
    bodies: Vec<Pending>,
    /// Link name -> (body index, or None for base-fixed; transform body -> link).
    link_frame: BTreeMap<&'a str, (Option<usize>, Iso)>,
    folded: Vec<FoldedLink>,
}

/// Folds fixed and locked joints (and the side branches) into the bodies of the moving chain
/// joints, by the parallel-axis theorem ([`MassProps::merge`]).
fn fold<'a>(links: &Links<'a>, tree: &Tree<'a>, roles: &Roles<'_>) -> Result<Folded<'a>, ModelError> {
    let mut bodies: Vec<Pending> = Vec::new();
    // Transform from the current body frame (or base) to the frame of the chain's current link.
    let mut t = Iso::identity();
    let mut link_frame: BTreeMap<&str, (Option<usize>, Iso)> = BTreeMap::new();
    link_frame.insert(tree.root, (None, Iso::identity()));
    let mut folded: Vec<FoldedLink> = Vec::new();
    fold_side(links, tree, roles, tree.root, Iso::identity(), None, &mut folded);
    for j in &tree.chain {
        let origin = roles.joint_iso(j);
        let child = links[j.child.link.as_str()];
        if roles.fixed_like(j) {
            t = t.then(&origin);
            if let Some(b) = bodies.last_mut() {
                b.props = b.props.merge(&MassProps::of_link(child, &t));
            }
            folded.push(FoldedLink {
                link: child.name.clone(),
                onto: bodies.last().map(|b| b.link.clone()),
                mass: child.inertial.mass.value,
                side_branch: false,
                behind_lock: roles.locked.contains_key(j.name.as_str()),
            });
            link_frame.insert(child.name.as_str(), (bodies.len().checked_sub(1), t));
            fold_side(links, tree, roles, child.name.as_str(), t, bodies.last_mut(), &mut folded);
        } else {
            let a = Vector3::from(j.axis.xyz.0);
            let norm = a.norm();
            if !(norm.is_finite() && norm > 1e-12) {
                return Err(ModelError::BadAxis { joint: j.name.clone(), axis: j.axis.xyz.0 });
            }
            bodies.push(Pending {
                joint: j.name.clone(),
                link: child.name.clone(),
                kind: if j.joint_type == urdf_rs::JointType::Prismatic {
                    JointKind::Prismatic
                } else {
                    JointKind::Revolute
                },
                fictitious: roles.fict.contains_key(j.name.as_str()),
                origin: t.then(&origin),
                axis: a / norm,
                props: MassProps::of_link(child, &Iso::identity()),
                damping_urdf: j.dynamics.as_ref().map_or(0.0, |d| d.damping),
            });
            t = Iso::identity();
            link_frame.insert(child.name.as_str(), (Some(bodies.len() - 1), t));
            fold_side(links, tree, roles, child.name.as_str(), t, bodies.last_mut(), &mut folded);
        }
    }
    Ok(Folded { bodies, link_frame, folded })
}

/// Folds the side branches hanging on chain link `link` (frame `t` in `body`; `None`: the base).
fn fold_side(
    links: &Links<'_>,
    tree: &Tree<'_>,
    roles: &Roles<'_>,
    link: &str,
    t: Iso,
    mut body: Option<&mut Pending>,
    folded: &mut Vec<FoldedLink>,
) {
    let mut stack: Vec<(&str, Iso, bool)> = vec![(link, t, false)];
    while let Some((l, tl, behind)) = stack.pop() {
        for j in tree.children.get(l).map_or(&[][..], |v| v.as_slice()) {
            if tree.on_chain.contains(j.name.as_str()) {
                continue;
            }
            let tc = tl.then(&roles.joint_iso(j));
            let child = links[j.child.link.as_str()];
            let behind = behind || roles.locked.contains_key(j.name.as_str());
            if let Some(b) = body.as_deref_mut() {
                b.props = b.props.merge(&MassProps::of_link(child, &tc));
            }
            folded.push(FoldedLink {
                link: child.name.clone(),
                onto: body.as_deref().map(|b| b.link.clone()),
                mass: child.inertial.mass.value,
                side_branch: true,
                behind_lock: behind,
            });
            stack.push((child.name.as_str(), tc, behind));
        }
    }
}

/// At least one body; every fictitious joint is one; every body has a mass and a physical inertia.
fn check_bodies(
    desc: &ModelDescription,
    sources: Sources<'_>,
    roles: &Roles<'_>,
    bodies: &[Pending],
) -> Result<(), ModelError> {
    if bodies.is_empty() {
        return Err(ModelError::NoJoints);
    }
    for f in roles.fict.keys() {
        if !bodies.iter().any(|b| b.joint == *f) {
            return Err(ModelError::UnknownJoint { file: sources.ron.to_string(), joint: f.to_string() });
        }
    }
    for b in bodies {
        let massless = desc.massless_links.contains(&b.link);
        if b.props.mass <= 0.0 && !massless {
            return Err(ModelError::NonPositiveMass { link: b.link.clone(), mass: b.props.mass });
        }
        check_inertia(&b.link, &b.props.inertia, massless || desc.unchecked_inertia_links.contains(&b.link))?;
    }
    Ok(())
}

/// The joint parameters by coordinate.
struct Params {
    armature: Vec<f64>,
    damping: Vec<f64>,
    stiffness: Vec<f64>,
    spring_damping: Vec<f64>,
}

/// The coordinates of eq. (2.1): actual joints first (chain order), then fictitious (chain
/// order); and each coordinate's armature, damping, and each spring's stiffness and damping.
fn coordinates(bodies: &[Pending], roles: &Roles<'_>) -> Result<(Coords, Params), ModelError> {
    let fictitious: Vec<bool> = bodies.iter().map(|b| b.fictitious).collect();
    let coords = Coords::of_chain(&fictitious);
    let (n, m) = (coords.n, coords.m);
    let mut p = Params {
        armature: vec![0.0; n + m],
        damping: vec![0.0; n],
        stiffness: vec![0.0; m],
        spring_damping: vec![0.0; m],
    };
    for (i, b) in bodies.iter().enumerate() {
        let c = coords.coord_of_body[i].0;
        if b.fictitious {
            let f = roles.fict[b.joint.as_str()];
            p.stiffness[c - n] = f.stiffness;
            p.spring_damping[c - n] = f.damping;
        } else {
            nonneg(&b.joint, "URDF dynamics damping", b.damping_urdf)?;
            p.damping[c] = b.damping_urdf;
            if let Some(a) = roles.acts.get(b.joint.as_str()) {
                p.armature[c] = a.reflected_inertia;
                if let Some(d) = a.damping {
                    p.damping[c] = d;
                }
            }
        }
    }
    Ok((coords, p))
}

/// The end point: its body, and its offset and rotation in that body's frame.
fn end_point(
    desc: &ModelDescription,
    link_frame: &BTreeMap<&str, (Option<usize>, Iso)>,
) -> Result<EndPoint, ModelError> {
    let (body, frame) = match link_frame.get(desc.end_point.link.as_str()) {
        Some((Some(b), f)) => (*b, *f),
        _ => return Err(ModelError::BadEndPoint { link: desc.end_point.link.clone() }),
    };
    let (ox, oy, oz) = desc.end_point.offset;
    Ok(EndPoint { body: BodyIdx(body), offset: frame.p + frame.r * Vector3::new(ox, oy, oz), rot: frame.r })
}
