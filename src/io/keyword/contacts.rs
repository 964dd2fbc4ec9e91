//! The two sides of the `*CONTACT_...` cards kept verbatim in a model, where each side is a part
//! or a part set: what a pose is checked against (how deep one side's nodes went into the other's
//! solids, `quality::penetrations`).

use super::fields::{parse_int, Card};
use crate::model::FeModel;

/// A contact whose slave and master sides are parts.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct ContactSides {
    /// The keyword (`*CONTACT_AUTOMATIC_SURFACE_TO_SURFACE_ID`).
    pub keyword: String,
    /// The contact id and heading of an `_ID` or `_TITLE` card.
    pub id: Option<u64>,
    pub title: String,
    /// Part ids of each side (part sets resolved).
    pub slave: Vec<u64>,
    pub master: Vec<u64>,
}

/// Every `*CONTACT_` block of the model whose SSTYP and MSTYP are 2 (part set) or 3 (part), with
/// its sets resolved. Blocks of other kinds (segment sets, node sets, all parts) are left out.
pub fn contact_sides(model: &FeModel) -> Vec<ContactSides> {
    let mut out = Vec::new();
    for b in &model.verbatim {
        let kw = b.keyword.as_str();
        if !kw.starts_with("*CONTACT_") {
            continue;
        }
        let mut data = b
            .text
            .lines()
            .skip(1)
            .filter(|l| !l.starts_with('$') && !l.starts_with('&'));
        let named = kw
            .trim_start_matches('*')
            .split('_')
            .any(|t| t == "ID" || t == "TITLE");
        let (mut id, mut title) = (None, String::new());
        if named {
            let Some(line) = data.next() else { continue };
            let card = Card::new(line, &[10, 70]);
            id = parse_int(card.raw(0)).and_then(|v| u64::try_from(v).ok());
            title = card.raw(1).trim().to_owned();
        }
        let Some(line) = data.next() else { continue };
        let card = Card::uniform(line, 10, 4);
        let int = |i: usize| parse_int(card.raw(i)).unwrap_or(0);
        let side = |set: i64, kind: i64| -> Option<Vec<u64>> {
            let set = u64::try_from(set).ok()?;
            match kind {
                3 => Some(vec![set]),
                2 => model
                    .part_sets
                    .iter()
                    .find(|s| s.id == set)
                    .map(|s| s.parts.clone()),
                _ => None,
            }
        };
        if let (Some(slave), Some(master)) = (side(int(0), int(2)), side(int(1), int(3))) {
            out.push(ContactSides {
                keyword: kw.to_owned(),
                id,
                title,
                slave,
                master,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{PartSet, VerbatimBlock};

    fn block(keyword: &str, text: &str) -> VerbatimBlock {
        VerbatimBlock {
            keyword: keyword.into(),
            text: text.into(),
        }
    }

    #[test]
    fn parts_and_part_sets_are_read_and_other_sides_left_out() {
        let mut m = FeModel::default();
        m.part_sets.push(PartSet {
            id: 1101,
            title: None,
            attributes: [0.0; 4],
            parts: vec![11, 12],
        });
        m.verbatim = vec![
            // As the reference body writes it: slave part 101, master part set 1101.
            block(
                "*CONTACT_AUTOMATIC_SURFACE_TO_SURFACE_ID",
                "*CONTACT_AUTOMATIC_SURFACE_TO_SURFACE_ID\n       101joint space tibia_r against femur_r\n$#    ssid      msid     sstyp     mstyp\n       101      1101         3         2\n       0.0       0.0\n",
            ),
            // Free format, part against part, no id card.
            block("*CONTACT_SURFACE_TO_SURFACE", "*CONTACT_SURFACE_TO_SURFACE\n5,6,3,3\n"),
            // A segment set against a part: not checked.
            block("*CONTACT_NODES_TO_SURFACE", "*CONTACT_NODES_TO_SURFACE\n7,8,0,3\n"),
            // A part set that does not exist: left out.
            block("*CONTACT_TIED_SURFACE_TO_SURFACE", "*CONTACT_TIED_SURFACE_TO_SURFACE\n9,77,3,2\n"),
            block("*CONSTRAINED_JOINT_SPHERICAL", "*CONSTRAINED_JOINT_SPHERICAL\n1,2\n"),
        ];
        let c = contact_sides(&m);
        assert_eq!(c.len(), 2);
        assert_eq!(c[0].id, Some(101));
        assert_eq!(c[0].title, "joint space tibia_r against femur_r");
        assert_eq!(
            (c[0].slave.clone(), c[0].master.clone()),
            (vec![101], vec![11, 12])
        );
        assert_eq!(
            (c[1].id, c[1].slave.clone(), c[1].master.clone()),
            (None, vec![5], vec![6])
        );
    }
}
