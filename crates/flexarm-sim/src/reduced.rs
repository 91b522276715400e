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

impl DeltaMap {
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
        let axis = |model: &Model, k: usize| {
            model.bodies().iter().find(|b| b.coord.0 == model.n() + k).map(|b| b.axis).unwrap_or_default()
        };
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
