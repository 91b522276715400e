//! Controllers on reduced models, plants discretised finely: the controller is built on one
//! model (say one spring per flexible link) and runs on a plant model with more fictitious joints
//! (say N beam segments per link). Both have the same actuated joints and end point; the
//! controller's deflection measurement is a linear map of the plant's fictitious angles
//! ([`DeltaMap`]), link by link:
//!
//! - **One spring in the link** ([`DeltaRule::TotalBending`]): `delta_j` is the link's total
//!   bending, the sum of the plant's fictitious angles between that link's actuated joint and the
//!   next (the rotation of the link's tip relative to its root, what the reduced model's single
//!   spring stands for).
//! - **`k` springs in the link** (a beam of `k` segments; [`DeltaRule::Chords`]): the
//!   controller's rigid segments follow the plant's chords. With both models from the same beam
//!   rule (uniform segments, a joint at the root and at every segment boundary), the plant's
//!   `N = b k` segments about an axis fall into `k` contiguous blocks of `b`; the controller's
//!   segment `j` takes the chord angle of block `j`, `Theta_j = (1/b) sum_(s in block j) theta_s`
//!   (the mean of the plant's absolute segment angles `theta_s = sum_(i <= s) delta_i`, which is
//!   the chord for small deflections), and `delta_j = Theta_j - Theta_(j-1)`. The controller's
//!   segment ends then lie on the plant's beam to first order in the deflection (the link's tip
//!   position is the plant's); its tip slope is the last chord's, not the plant's. Of the maps
//!   tried for the spillover-safe designs (block sums, chords, and one matching the tip's
//!   position and slope), the chords gave the smallest tracking error (docs/reproduction.md).
//!   The plant's count about each axis must be a multiple of `k`.
//!
//! - **Strain gauges** ([`DeltaMap::strain_gauges`], `sensors.strain_gauges`): what a real arm
//!   measures. The gauge of the controller's `delta_j` sits at a station along its link and reads
//!   the bending moment there, i.e. the plant's spring nearest to the station (about the same
//!   axis), `M_i = K_i delta_i`. It is calibrated as a gauge bridge is, by a static force `P` at the
//!   link's tip, perpendicular to the straight link: then every spring carries `M = P (L - s)`
//!   (`s` its distance from the link's root, `L` the link's length), so the plant's spring reads
//!   `delta_i = P (L - s_i) / K_i` and the controller's model has `delta_j = P (L - s_j) / K_j`;
//!   the reading `c_j delta_i` with `c_j = ((L - s_j) / K_j) / ((L - s_i) / K_i)` is the model's
//!   deflection under any such load. Under any other shape (a vibration mode, gravity along a
//!   moving arm) it is not: the gauge measures the moment at its station, not the model's
//!   coordinate. One plant spring per gauge: no oracle of the plant's shape.
//!
//! The total-bending rule is kept for one spring per link (the reduced-model study of `cargo xtask
//! reproduce` and its numbers); [`DeltaMap::chords`] applies the chord rule to any `k`, one spring
//! included.

use crate::error::SimError;
use flexarm_model::{CoordKind, Model};

/// How a link's springs in the controller's model read the plant's (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DeltaRule {
    /// The link's total bending (a link with one spring; one with several takes the chords).
    TotalBending,
    /// The plant's chords, block by block.
    Chords,
}

/// For each of the controller's fictitious coordinates, the plant's fictitious coordinates
/// (indices into `delta`) and the weights of the linear combination it measures.
#[derive(Clone, Debug, PartialEq)]
pub struct DeltaMap {
    /// `groups[j]`: the plant's fictitious coordinates in the controller's `delta_j`.
    pub groups: Vec<Vec<usize>>,
    /// `weights[j][i]`: the weight of `groups[j][i]` (all 1 for a sum).
    pub weights: Vec<Vec<f64>>,
    /// The plant's number of fictitious coordinates.
    pub plant_m: usize,
}

/// The link (index of the preceding actual joint, in chain order) of each fictitious coordinate.
fn links_of(model: &Model) -> Vec<(usize, Option<usize>)> {
    // (fictitious index k, link = number of actual joints before it in the chain minus 1).
    let mut out = Vec::new();
    let mut actual_seen = 0usize;
    for b in model.bodies() {
        match b.coord_kind {
            CoordKind::Actual => actual_seen += 1,
            CoordKind::Fictitious => out.push((b.coord.0 - model.n(), actual_seen.checked_sub(1))),
        }
    }
    out
}

/// The joint axis of fictitious coordinate `k` (body axes).
fn axis(model: &Model, k: usize) -> nalgebra::Vector3<f64> {
    model.bodies().iter().find(|b| b.coord.0 == model.n() + k).map(|b| b.axis).unwrap_or_default()
}

/// Distance of each fictitious joint from its link's root (the preceding actual joint, or the base)
/// along the chain, and the length of that link (to the next actual joint, or to the end point),
/// indexed by fictitious coordinate.
fn stations_of(model: &Model) -> Vec<(f64, f64)> {
    let bodies = model.bodies();
    let n = model.n();
    let mut out = vec![(0.0, 0.0); model.m()];
    // Cumulative distance along the chain, restarted at each actual joint.
    let mut start = 0usize;
    while start < bodies.len() {
        let mut end = start + 1;
        while end < bodies.len() && bodies[end].coord_kind != CoordKind::Actual {
            end += 1;
        }
        // Bodies start..end form one link's run: its root body (an actual joint, or a fictitious
        // one at the base) and the fictitious joints after it, at the root's distance 0.
        let mut s = 0.0;
        let mut at = Vec::new();
        for (i, b) in bodies.iter().enumerate().take(end).skip(start) {
            if i > start {
                s += b.origin_pos.norm();
            }
            if b.coord_kind == CoordKind::Fictitious {
                at.push((b.coord.0 - n, s));
            }
        }
        let length =
            if end < bodies.len() { s + bodies[end].origin_pos.norm() } else { s + model.end_point().offset.norm() };
        for (k, s) in at {
            out[k] = (s, length);
        }
        start = end;
    }
    out
}

impl DeltaMap {
    /// Strain gauges (see the module docs): the controller's `delta_j` read from the plant's spring
    /// nearest to `stations[j]` (a fraction of the link's length from its root, in `[0, 1)`) about
    /// the same axis in the same link, calibrated by a static tip force. `plant` may be `controller`
    /// itself (a gauge on the one-model arm). Errors name `sensors.strain_gauges`.
    pub fn strain_gauges(controller: &Model, plant: &Model, stations: &[f64]) -> Result<DeltaMap, SimError> {
        let bad = |reason: String| SimError::BadField { field: "sensors.strain_gauges".into(), reason };
        if stations.len() != controller.m() {
            return Err(bad(format!(
                "stations has {} entries: one per fictitious joint of the controller's model ({})",
                stations.len(),
                controller.m()
            )));
        }
        if let Some(j) = stations.iter().position(|s| !(s.is_finite() && (0.0..1.0).contains(s))) {
            return Err(bad(format!("stations[{j}] = {} must lie in [0, 1) (a fraction of the link)", stations[j])));
        }
        if controller.n() != plant.n() {
            return Err(bad(format!("the plant has {} actuated joints, the model {}", plant.n(), controller.n())));
        }
        let (c, p) = (links_of(controller), links_of(plant));
        let (cs, ps) = (stations_of(controller), stations_of(plant));
        let mut groups = vec![Vec::new(); controller.m()];
        let mut weights = vec![Vec::new(); controller.m()];
        for &(k, link) in &c {
            let (s_j, length) = cs[k];
            let at = stations[k] * length;
            let ax = axis(controller, k);
            let nearest = p
                .iter()
                .filter(|(i, l)| *l == link && axis(plant, *i).dot(&ax) > 1.0 - 1e-9)
                .map(|(i, _)| *i)
                .min_by(|&a, &b| (ps[a].0 - at).abs().total_cmp(&(ps[b].0 - at).abs()));
            let Some(i) = nearest else {
                return Err(bad(format!("delta_{}: the plant has no spring about its axis in its link", k + 1)));
            };
            let (s_i, length_p) = ps[i];
            let (Kj, Ki) = (controller.stiffness()[k], plant.stiffness()[i]);
            let (arm_j, arm_i) = (length - s_j, length_p - s_i);
            if !(arm_j > 0.0 && arm_i > 0.0 && Kj > 0.0 && Ki > 0.0) {
                return Err(bad(format!(
                    "delta_{}: its spring or the plant's at the station is at the link's tip or has no stiffness, so a tip load does not calibrate it",
                    k + 1
                )));
            }
            groups[k] = vec![i];
            weights[k] = vec![(arm_j / Kj) / (arm_i / Ki)];
        }
        Ok(DeltaMap { groups, weights, plant_m: plant.m() })
    }

    /// The map a scenario's controller reads its deflections through: strain gauges when the
    /// sensors have them, else the reduced-model rule for a finer plant ([`DeltaMap::link_sums`]),
    /// else the identity.
    pub fn for_scenario(
        controller: &Model,
        plant: Option<&Model>,
        sensors: &crate::SensorConfig,
    ) -> Result<DeltaMap, SimError> {
        match (&sensors.strain_gauges, plant) {
            (Some(g), _) => DeltaMap::strain_gauges(controller, plant.unwrap_or(controller), &g.stations),
            (None, Some(p)) => DeltaMap::link_sums(controller, p),
            (None, None) => Ok(DeltaMap::identity(controller.m())),
        }
    }

    /// The identity: the same model for controller and plant.
    pub fn identity(m: usize) -> DeltaMap {
        DeltaMap { groups: (0..m).map(|j| vec![j]).collect(), weights: vec![vec![1.0]; m], plant_m: m }
    }

    /// The controller's `delta_j` as a row over the plant's fictitious coordinates.
    pub fn row(&self, j: usize) -> Vec<f64> {
        let mut r = vec![0.0; self.plant_m];
        for (&i, &w) in self.groups[j].iter().zip(&self.weights[j]) {
            r[i] += w;
        }
        r
    }

    /// The map from the plant to the controller's model: total bending for a link with one
    /// spring, chords for a link with several (see the module docs).
    pub fn link_sums(controller: &Model, plant: &Model) -> Result<DeltaMap, SimError> {
        Self::by_rule(controller, plant, DeltaRule::TotalBending)
    }

    /// The chord rule for every link, one spring included (see the module docs).
    pub fn chords(controller: &Model, plant: &Model) -> Result<DeltaMap, SimError> {
        Self::by_rule(controller, plant, DeltaRule::Chords)
    }

    /// `single`: the rule of a link with one spring; a link with several takes the chords.
    fn by_rule(controller: &Model, plant: &Model, single: DeltaRule) -> Result<DeltaMap, SimError> {
        let bad = |reason: String| SimError::BadField { field: "plant_model".into(), reason };
        if controller.n() != plant.n() {
            return Err(bad(format!(
                "the plant has {} actuated joints, the controller's model {}",
                plant.n(),
                controller.n()
            )));
        }
        let c = links_of(controller);
        let p = links_of(plant);
        let same_axis = |a: nalgebra::Vector3<f64>, b: nalgebra::Vector3<f64>| a.dot(&b) > 1.0 - 1e-9;
        let mut groups = vec![Vec::new(); controller.m()];
        let mut weights = vec![Vec::new(); controller.m()];
        let mut links: Vec<Option<usize>> = Vec::new();
        for &(_, l) in &c {
            if !links.contains(&l) {
                links.push(l);
            }
        }
        for link in links {
            let mine: Vec<usize> = c.iter().filter(|(_, l)| *l == link).map(|(k, _)| *k).collect();
            let theirs: Vec<usize> = p.iter().filter(|(_, l)| *l == link).map(|(i, _)| *i).collect();
            if theirs.is_empty() {
                return Err(bad(format!(
                    "the controller's delta_{} has no counterpart: the plant's link has no fictitious joint",
                    mine[0] + 1
                )));
            }
            if let ([k], DeltaRule::TotalBending) = (&mine[..], single) {
                weights[*k] = vec![1.0; theirs.len()];
                groups[*k] = theirs;
                continue;
            }
            // Several springs in the link: by axis, contiguous equal blocks in chain order.
            let mut done = vec![false; mine.len()];
            for (a, &k) in mine.iter().enumerate() {
                if done[a] {
                    continue;
                }
                let ax = axis(controller, k);
                let cs: Vec<usize> = mine.iter().copied().filter(|&k2| same_axis(axis(controller, k2), ax)).collect();
                let ps: Vec<usize> = theirs.iter().copied().filter(|&i| same_axis(axis(plant, i), ax)).collect();
                if ps.is_empty() || !ps.len().is_multiple_of(cs.len()) {
                    return Err(bad(format!(
                        "the controller's model has {} fictitious joints (delta_{}..) about one axis in a link where the plant has {}: the plant's count must be a positive multiple of the controller's",
                        cs.len(),
                        cs[0] + 1,
                        ps.len()
                    )));
                }
                // Theta_j = (1/b) sum over block j of theta_s, theta_s = sum_(i <= s) delta_i:
                // delta_i's weight in Theta_j is 1 before the block, (end - i)/b inside, 0 after.
                let b = ps.len() / cs.len();
                let theta = |j: usize, i: usize| -> f64 {
                    let (lo, hi) = (j * b, (j + 1) * b);
                    if i < lo {
                        1.0
                    } else if i < hi {
                        (hi - i) as f64 / b as f64
                    } else {
                        0.0
                    }
                };
                for (j, &kc) in cs.iter().enumerate() {
                    for (i, &pi) in ps.iter().enumerate() {
                        let w = theta(j, i) - if j > 0 { theta(j - 1, i) } else { 0.0 };
                        if w.abs() > 0.0 {
                            groups[kc].push(pi);
                            weights[kc].push(w);
                        }
                    }
                    if let Some(pos) = mine.iter().position(|&x| x == kc) {
                        done[pos] = true;
                    }
                }
            }
        }
        Ok(DeltaMap { groups, weights, plant_m: plant.m() })
    }

    /// The controller's deflections from the plant's.
    pub fn reduce(&self, plant_delta: &[f64], out: &mut [f64]) {
        for ((o, g), w) in out.iter_mut().zip(&self.groups).zip(&self.weights) {
            *o = g.iter().zip(w).map(|(&i, &w)| w * plant_delta[i]).sum();
        }
    }
}
