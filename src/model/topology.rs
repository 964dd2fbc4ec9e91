//! Connectivity resolved from ids to indices, built once for the code that loops over elements.

use std::collections::HashMap;

use super::FeModel;

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TopologyError {
    #[error("node id {id} is defined twice")]
    DuplicateNode { id: u64 },
    #[error("element {element} refers to node {node}, which is not defined")]
    DanglingNode { element: u64, node: u64 },
    #[error("the model has {count} nodes, more than 32-bit indices can address")]
    TooManyNodes { count: usize },
}

/// Node-id lookup and per-element node indices (into `FeModel::nodes`), aligned with
/// `FeModel::elements`. Unused slots are `u32::MAX`; a beam's orientation node is not resolved.
#[derive(Debug, Clone)]
pub struct Topology {
    pub node_index: HashMap<u64, u32>,
    pub element_nodes: Vec<[u32; 8]>,
}

impl Topology {
    pub fn new(model: &FeModel) -> Result<Self, TopologyError> {
        if model.nodes.len() >= u32::MAX as usize {
            return Err(TopologyError::TooManyNodes {
                count: model.nodes.len(),
            });
        }
        let mut node_index = HashMap::with_capacity(model.nodes.len());
        for (i, n) in model.nodes.iter().enumerate() {
            if node_index.insert(n.id, i as u32).is_some() {
                return Err(TopologyError::DuplicateNode { id: n.id });
            }
        }
        let mut element_nodes = Vec::with_capacity(model.elements.len());
        for e in &model.elements {
            let mut idx = [u32::MAX; 8];
            for (slot, &nid) in idx.iter_mut().zip(e.node_ids()) {
                *slot = *node_index.get(&nid).ok_or(TopologyError::DanglingNode {
                    element: e.id,
                    node: nid,
                })?;
            }
            element_nodes.push(idx);
        }
        Ok(Topology {
            node_index,
            element_nodes,
        })
    }

    /// The node indices of element `i` (its geometric nodes only).
    pub fn nodes_of(&self, model: &FeModel, i: usize) -> &[u32] {
        let n = model.elements.get(i).map_or(0, |e| e.kind.node_count());
        self.element_nodes.get(i).map_or(&[], |a| &a[..n])
    }
}
