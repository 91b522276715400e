//! Controllers on reduced models, plants discretised finely: the controller is built on one
//! model (say one spring per flexible link) and runs on a plant model with more fictitious joints
//! (say N beam segments per link). Both have the same actuated joints and end point; the
//! controller's deflection measurement `delta_j` is the plant's total bending of the same link:
//! the sum of the plant's fictitious angles between that link's actuated joint and the next
//! (the rotation of the link's tip relative to its root, what the reduced model's single spring
//! stands for).

use crate::error::SimError;
use flexarm_model::{CoordKind, Model};

/// For each of the controller's fictitious coordinates, the plant's fictitious coordinates
/// (indices into `delta`) whose sum it measures.
#[derive(Clone, Debug, PartialEq)]
pub struct DeltaMap {
    /// `groups[j]`: the plant's fictitious coordinates summed into the controller's `delta_j`.
    pub groups: Vec<Vec<usize>>,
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
        DeltaMap { groups: (0..m).map(|j| vec![j]).collect(), plant_m: m }
    }

    /// The link-wise sums from the plant to the controller's model (see the module docs).
    pub fn link_sums(controller: &Model, plant: &Model) -> Result<DeltaMap, SimError> {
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
        let mut groups = vec![Vec::new(); controller.m()];
        let mut used = vec![None; controller.n() + 1];
        for &(k, link) in &c {
            let slot = link.map_or(controller.n(), |l| l);
            if let Some(other) = used[slot] {
                return Err(bad(format!(
                    "the controller's model has two fictitious joints (delta_{} and delta_{}) in one link: a reduced model has at most one per link",
                    other + 1,
                    k + 1
                )));
            }
            used[slot] = Some(k);
            groups[k] = p.iter().filter(|(_, l)| *l == link).map(|(i, _)| *i).collect();
            if groups[k].is_empty() {
                return Err(bad(format!(
                    "the controller's delta_{} has no counterpart: the plant's link has no fictitious joint",
                    k + 1
                )));
            }
        }
        Ok(DeltaMap { groups, plant_m: plant.m() })
    }

    /// The controller's deflections from the plant's.
    pub fn reduce(&self, plant_delta: &[f64], out: &mut [f64]) {
        for (o, g) in out.iter_mut().zip(&self.groups) {
            *o = g.iter().map(|&i| plant_delta[i]).sum();
        }
    }
}
