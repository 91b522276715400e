//! The models shipped in `models/`, compiled in so tests, benches and examples need no files.

use crate::{Model, Sources};

macro_rules! shipped {
    ($(#[$doc:meta])* $fn:ident, $name:literal) => {
        $(#[$doc])*
        pub fn $fn() -> Model {
            let ron = include_str!(concat!("../models/", $name, ".ron"));
            let urdf = include_str!(concat!("../models/", $name, ".urdf"));
            let sources = Sources { ron: concat!("models/", $name, ".ron"), urdf: concat!("models/", $name, ".urdf") };
            match Model::from_strs(ron, urdf, sources) {
                Ok(model) => model,
                // The shipped files are checked by this crate's tests; a failure here is a broken build.
                Err(e) => panic!("shipped model {} is invalid: {e}", $name),
            }
        }
    };
}

shipped!(
    /// The paper's two-link arm (§5.1): `q = [q1, q2]`, `delta = [delta1]`, chain `q1 -> delta1 -> q2`.
    bodur_sezer_2link, "bodur_sezer_2link"
);
shipped!(
    /// A planar three-link rigid arm (`n = 3`, `m = 0`) with task space `(x, y, theta)`.
    planar_3r, "planar_3r"
);
shipped!(
    /// PUMA 560 with Corke's parameters (`n = 6`, `m = 0`), task space position + yaw-pitch-roll.
    puma560, "puma560"
);
shipped!(
    /// PUMA 560 with the wrist fixed (`n = 3`, `m = 0`), task space position: Fu et al.'s three-joint cases.
    puma560_3j, "puma560_3j"
);
shipped!(
    /// PUMA 560 with each link split by a fictitious joint (`n = 6`, `m = 6`).
    puma560_flex, "puma560_flex"
);

/// The URDF and RON text of a shipped model, by name, for tests that edit them.
pub fn shipped_text(name: &str) -> Option<(&'static str, &'static str)> {
    Some(match name {
        "bodur_sezer_2link" => {
            (include_str!("../models/bodur_sezer_2link.ron"), include_str!("../models/bodur_sezer_2link.urdf"))
        }
        "planar_3r" => (include_str!("../models/planar_3r.ron"), include_str!("../models/planar_3r.urdf")),
        "puma560" => (include_str!("../models/puma560.ron"), include_str!("../models/puma560.urdf")),
        "puma560_3j" => (include_str!("../models/puma560_3j.ron"), include_str!("../models/puma560_3j.urdf")),
        "puma560_flex" => (include_str!("../models/puma560_flex.ron"), include_str!("../models/puma560_flex.urdf")),
        _ => return None,
    })
}
