//! The topological graph of the global world model, built online on the CPU per env.
//!
//! Node 0 is always the goal (its position estimated from the `goal` observation). Explored
//! nodes are added when the robot is farther than `d_node` from every explored node; each new
//! explored node proposes frontier nodes `d_node` away in the 8 fixed directions whose predicted
//! feasibility exceeds ½ (all 8 without a local model). A frontier the robot comes within
//! `d_node / 2` of becomes explored. Edges are passable links: the robot's own moves between
//! explored nodes (weight exp(−distance)) and explored → proposed frontier (weight
//! exp(−d_node) × predicted feasibility), plus a virtual goal ↔ current-node edge of weight 1
//! so the goal's features reach the graph; a weight of 0 means not passable. The GAT uses the
//! weights as attention biases (gat.rs).

use serde::{Deserialize, Serialize};

use super::directions::{self, NUM_DIRECTIONS};

/// The index of the goal node.
pub const GOAL_NODE: usize = 0;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum NodeKind {
    Goal,
    Explored,
    /// An explored node where something worth remembering was seen (an `alert`).
    Key,
    Frontier,
}

impl NodeKind {
    fn index(self) -> usize {
        self as usize
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Node {
    pub pos: [f32; 2],
    pub kind: NodeKind,
    pub visits: u32,
    /// Detached encoder latent from the last visit (zeros until visited).
    pub embedding: Vec<f32>,
    /// Semantic class confidences from the last visit.
    pub semantic: Vec<f32>,
    /// Historical risk: a decaying maximum of the predicted risk at visits.
    pub risk: f32,
}

/// What the agent saw at one step, in the episode's start frame.
pub struct Sighting<'a> {
    pub pos: [f32; 2],
    pub heading: f32,
    pub goal: [f32; 2],
    pub embedding: &'a [f32],
    pub semantic: &'a [f32],
    pub risk: f32,
    /// Per direction, the predicted feasibility (None: no local model).
    pub feasibility: Option<&'a [f32]>,
    pub key: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TopoGraph {
    pub nodes: Vec<Node>,
    /// Undirected passable edges `(a, b, weight)`.
    pub edges: Vec<(usize, usize, f32)>,
    /// The explored node the robot is at.
    pub current: Option<usize>,
    pub max_nodes: usize,
    pub d_node: f32,
}

/// Risk memory decays by this factor at each new visit.
const RISK_DECAY: f32 = 0.9;

fn dist(a: [f32; 2], b: [f32; 2]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

impl TopoGraph {
    pub fn new(max_nodes: usize, d_node: f32) -> Self {
        Self {
            nodes: Vec::new(),
            edges: Vec::new(),
            current: None,
            max_nodes: max_nodes.max(2),
            d_node,
        }
    }

    fn nearest(&self, pos: [f32; 2], kinds: &[NodeKind]) -> Option<(usize, f32)> {
        self.nodes
            .iter()
            .enumerate()
            .filter(|(_, n)| kinds.contains(&n.kind))
            .map(|(i, n)| (i, dist(n.pos, pos)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }

    fn push(&mut self, node: Node) -> Option<usize> {
        (self.nodes.len() < self.max_nodes).then(|| {
            self.nodes.push(node);
            self.nodes.len() - 1
        })
    }

    fn link(&mut self, a: usize, b: usize, weight: f32) {
        if a != b
            && !self
                .edges
                .iter()
                .any(|&(x, y, _)| (x, y) == (a, b) || (x, y) == (b, a))
        {
            self.edges.push((a, b, weight));
        }
    }

    fn blank(&self, pos: [f32; 2], kind: NodeKind, s: &Sighting) -> Node {
        Node {
            pos,
            kind,
            visits: 0,
            embedding: vec![0.0; s.embedding.len()],
            semantic: vec![0.0; s.semantic.len()],
            risk: 0.0,
        }
    }

    /// Fold one step's sighting into the graph.
    pub fn update(&mut self, s: &Sighting) {
        if self.nodes.is_empty() {
            let goal = self.blank(s.goal, NodeKind::Goal, s);
            self.nodes.push(goal);
        }
        self.nodes[GOAL_NODE].pos = s.goal;
        let explored = [NodeKind::Explored, NodeKind::Key];
        let here = match self.nearest(s.pos, &explored) {
            Some((i, d)) if d <= self.d_node => Some(i),
            _ => match self.nearest(s.pos, &[NodeKind::Frontier]) {
                Some((i, d)) if d <= self.d_node / 2.0 => {
                    self.nodes[i].kind = NodeKind::Explored;
                    self.propose_frontiers(i, s);
                    Some(i)
                }
                _ => {
                    let node = self.blank(s.pos, NodeKind::Explored, s);
                    let added = self.push(node);
                    if let Some(i) = added {
                        self.propose_frontiers(i, s);
                    }
                    added.or(self.current)
                }
            },
        };
        let Some(here) = here else { return };
        if self.current != Some(here) {
            if let Some(prev) = self.current {
                let w = (-dist(self.nodes[prev].pos, self.nodes[here].pos)).exp();
                self.link(prev, here, w);
            }
            let node = &mut self.nodes[here];
            node.visits += 1;
            node.embedding = s.embedding.to_vec();
            node.semantic = s.semantic.to_vec();
            node.risk = (node.risk * RISK_DECAY).max(s.risk);
        }
        if s.key {
            self.nodes[here].kind = NodeKind::Key;
        }
        self.current = Some(here);
        self.edges.retain(|&(a, b, _)| a != 0 && b != 0);
        self.link(0, here, 1.0);
    }

    fn propose_frontiers(&mut self, from: usize, s: &Sighting) {
        let origin = self.nodes[from].pos;
        for k in 0..NUM_DIRECTIONS {
            let feasible = s.feasibility.map_or(1.0, |f| f[k]);
            if feasible <= 0.5 {
                continue;
            }
            let a = s.heading + directions::angle(k);
            let pos = [
                origin[0] + self.d_node * a.cos(),
                origin[1] + self.d_node * a.sin(),
            ];
            let free = self.nodes[1..]
                .iter()
                .all(|n| dist(n.pos, pos) > self.d_node / 2.0);
            if free {
                let node = self.blank(pos, NodeKind::Frontier, s);
                if let Some(i) = self.push(node) {
                    self.link(from, i, (-self.d_node).exp() * feasible);
                }
            }
        }
    }

    /// Whether node `i` may be chosen as a sub-goal: any node but the one the robot is at.
    pub fn is_candidate(&self, i: usize) -> bool {
        i < self.nodes.len() && Some(i) != self.current
    }

    /// Node `i` relative to the robot: (distance, robot-frame bearing).
    pub fn relative(&self, i: usize, pos: [f32; 2], heading: f32) -> (f32, f32) {
        let p = self.nodes[i].pos;
        let (dx, dy) = (p[0] - pos[0], p[1] - pos[1]);
        (
            (dx * dx + dy * dy).sqrt(),
            directions::wrap(dy.atan2(dx) - heading),
        )
    }
}

/// Width of one node's feature row for a latent of `d_latent` and `categories` classes.
pub fn node_feature_len(d_latent: usize, categories: usize) -> usize {
    d_latent + categories + 10
}

/// The graph padded to `max_nodes` for the network: features `[N * F]`, edge weights `[N * N]`,
/// node mask, candidate mask and each node's (distance, bearing) from the robot, all flat f32
/// rows.
#[derive(Clone, Debug, PartialEq)]
pub struct Padded {
    pub features: Vec<f32>,
    pub adjacency: Vec<f32>,
    pub node_mask: Vec<f32>,
    pub candidate_mask: Vec<f32>,
    pub relative: Vec<f32>,
}

/// Scale of distances and counts in node features (keeps them near unit range).
const SCALE: f32 = 10.0;

impl TopoGraph {
    pub fn padded(
        &self,
        pos: [f32; 2],
        heading: f32,
        d_latent: usize,
        categories: usize,
    ) -> Padded {
        let (n, f) = (self.max_nodes, node_feature_len(d_latent, categories));
        let mut p = Padded {
            features: vec![0.0; n * f],
            adjacency: vec![0.0; n * n],
            node_mask: vec![0.0; n],
            candidate_mask: vec![0.0; n],
            relative: vec![0.0; 2 * n],
        };
        for (i, node) in self.nodes.iter().enumerate() {
            let row = &mut p.features[i * f..(i + 1) * f];
            row[..d_latent].copy_from_slice(&node.embedding);
            row[d_latent..d_latent + categories].copy_from_slice(&node.semantic);
            let (d, b) = self.relative(i, pos, heading);
            let rest = &mut row[d_latent + categories..];
            rest[0] = node.visits as f32 / SCALE;
            rest[1] = dist(node.pos, self.nodes[GOAL_NODE].pos) / SCALE;
            rest[2] = node.risk;
            rest[3 + node.kind.index()] = 1.0;
            rest[7] = d / SCALE;
            rest[8] = b.cos();
            rest[9] = b.sin();
            p.node_mask[i] = 1.0;
            p.candidate_mask[i] = self.is_candidate(i) as u8 as f32;
            p.relative[2 * i..2 * i + 2].copy_from_slice(&[d, b]);
        }
        for &(a, b, w) in &self.edges {
            if w > 0.0 {
                p.adjacency[a * n + b] = w;
                p.adjacency[b * n + a] = w;
            }
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sight(pos: [f32; 2]) -> Sighting<'static> {
        Sighting {
            pos,
            heading: 0.0,
            goal: [5.0, 0.0],
            embedding: &[1.0, 2.0],
            semantic: &[0.5],
            risk: 0.1,
            feasibility: None,
            key: false,
        }
    }

    #[test]
    fn grows_explored_and_frontier_nodes() {
        let mut g = TopoGraph::new(32, 1.0);
        g.update(&sight([0.0, 0.0]));
        assert_eq!(g.nodes[0].kind, NodeKind::Goal);
        assert_eq!(g.nodes[1].kind, NodeKind::Explored);
        assert_eq!(g.nodes.len(), 2 + 8);
        g.update(&sight([0.4, 0.0]));
        assert_eq!(g.current, Some(1));
        // Walking onto the frontier straight ahead turns it into an explored node.
        g.update(&sight([1.05, 0.0]));
        assert_eq!(g.nodes[2].kind, NodeKind::Explored);
        assert_eq!(g.current, Some(2));
        assert!(g.edges.iter().any(|&(a, b, _)| (a, b) == (1, 2)));
        let p = g.padded([1.05, 0.0], 0.0, 2, 1);
        assert_eq!(p.candidate_mask[2], 0.0);
        assert_eq!(p.candidate_mask[0], 1.0);
        assert_eq!(p.node_mask.iter().sum::<f32>(), g.nodes.len() as f32);
    }

    #[test]
    fn respects_the_node_budget() {
        let mut g = TopoGraph::new(4, 1.0);
        for i in 0..10 {
            g.update(&sight([i as f32 * 2.0, 0.0]));
        }
        assert_eq!(g.nodes.len(), 4);
    }
}
