//! The node pairs of `*CONSTRAINED_JOINT_*` cards kept verbatim in a model: the nodes that a joint
//! ties together and that must stay coincident when the model is repositioned.

use super::fields::{parse_int, Card};
use crate::model::FeModel;

/// One node pair of a joint card.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct JointPair {
    /// The keyword (`*CONSTRAINED_JOINT_SPHERICAL_ID`).
    pub keyword: String,
    /// The joint id of an `_ID` card.
    pub joint_id: Option<u64>,
    pub nodes: (u64, u64),
}

/// Node pairs (N1-N2, N3-N4, N5-N6) of every `*CONSTRAINED_JOINT_*` block of the model, except the
/// `*CONSTRAINED_JOINT_STIFFNESS_*` cards (they hold joint ids and coordinate systems, not nodes).
pub fn joint_node_pairs(model: &FeModel) -> Vec<JointPair> {
    let mut out = Vec::new();
    for b in &model.verbatim {
        let kw = b.keyword.as_str();
        if !kw.starts_with("*CONSTRAINED_JOINT_") || kw.starts_with("*CONSTRAINED_JOINT_STIFFNESS")
        {
            continue;
        }
        let mut data = b.text.lines().skip(1).filter(|l| !l.starts_with('$'));
        let has_id = kw.contains("_ID");
        let mut joint_id = None;
        if has_id {
            let Some(line) = data.next() else { continue };
            joint_id =
                parse_int(Card::uniform(line, 10, 1).raw(0)).and_then(|v| u64::try_from(v).ok());
        }
        let Some(line) = data.next() else { continue };
        let card = Card::uniform(line, 10, 6);
        let id = |i: usize| {
            parse_int(card.raw(i))
                .and_then(|v| u64::try_from(v).ok())
                .unwrap_or(0)
        };
        for k in 0..3 {
            let (a, b) = (id(2 * k), id(2 * k + 1));
            if a != 0 && b != 0 {
                out.push(JointPair {
                    keyword: kw.to_string(),
                    joint_id,
                    nodes: (a, b),
                });
            }
        }
    }
    out
}
