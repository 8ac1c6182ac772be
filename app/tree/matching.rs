//! Ordered-tree matching: which node of one tree is which node of another.
//!
//! When a tree is replaced (a text edit, File > Open, a new chat version) its nodes get new ids, so anything
//! keyed by id (breakpoints, the selection, change marks) would land on unrelated nodes. The matching pairs
//! nodes of the old and new tree so those keys can follow the nodes. It works top-down from the roots (main
//! root with main root, named roots by name): the children of each matched pair are aligned in order, first
//! by whole-subtree equality, then, in the gaps left between those anchors, by the node's own content (kind,
//! call and arguments, attributes), then by the node's family (a leaf by its keyword). A bottom-up pass then
//! pairs moved subtrees that are still unmatched by their content anywhere in the tree. Common prefixes and
//! suffixes are trimmed before any alignment, and long lists fall back to a greedy order-preserving pass, so
//! the cost stays close to linear in the tree size.

use super::{Family, NodeId, Tree};
use std::collections::hash_map::DefaultHasher;
use std::collections::{HashMap, HashSet, VecDeque};
use std::hash::{Hash, Hasher};

/// A one-to-one pairing of nodes of an old tree with nodes of a new tree.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Matching {
    new_to_old: HashMap<NodeId, NodeId>,
    old_to_new: HashMap<NodeId, NodeId>,
    /// New nodes paired by the bottom-up pass: the top of a subtree that moved (out of order or elsewhere).
    moved: HashSet<NodeId>,
}

impl Matching {
    /// The old node that the new node `new` is, if it has one.
    pub fn old_of(&self, new: NodeId) -> Option<NodeId> {
        self.new_to_old.get(&new).copied()
    }

    /// The new node that the old node `old` became, if it survived.
    pub fn new_of(&self, old: NodeId) -> Option<NodeId> {
        self.old_to_new.get(&old).copied()
    }

    /// Whether the new node `new` tops a subtree that was moved: it matches an old node, but not where the
    /// in-order alignment of its parent's children put it.
    pub fn was_moved(&self, new: NodeId) -> bool {
        self.moved.contains(&new)
    }

    /// Number of matched pairs.
    pub fn len(&self) -> usize {
        self.new_to_old.len()
    }

    /// Whether no node is matched.
    pub fn is_empty(&self) -> bool {
        self.new_to_old.is_empty()
    }

    /// The pairs as (old, new), in no particular order.
    pub fn pairs(&self) -> impl Iterator<Item = (NodeId, NodeId)> + '_ {
        self.old_to_new.iter().map(|(&o, &n)| (o, n))
    }

    fn pair(&mut self, old: NodeId, new: NodeId) -> bool {
        if self.old_to_new.contains_key(&old) || self.new_to_old.contains_key(&new) {
            return false;
        }
        self.old_to_new.insert(old, new);
        self.new_to_old.insert(new, old);
        true
    }
}

/// Per-node hashes of one tree: its own content and its whole subtree.
struct Hashes {
    own: Vec<u64>,
    sub: Vec<u64>,
    /// The alignment key of last resort: the family, or a leaf's keyword.
    shape: Vec<u64>,
}

fn hash_of(v: impl Hash) -> u64 {
    let mut h = DefaultHasher::new();
    v.hash(&mut h);
    h.finish()
}

fn hashes(t: &Tree) -> Hashes {
    let n = t.id_bound();
    let mut own = vec![0; n];
    let mut sub = vec![0; n];
    let mut shape = vec![0; n];
    let order = t.all_preorder();
    for &id in &order {
        let node = t.node(id);
        // Debug text of the kind and attributes is their full value; spans and ids are not part of it.
        own[id.0 as usize] = hash_of(format!("{:?}|{:?}", node.kind, node.attrs));
        shape[id.0 as usize] = match node.kind.family() {
            Family::Leaf => hash_of(("leaf", node.kind.keyword())),
            Family::Decorator => hash_of("decorator"),
            Family::Composite => hash_of("composite"),
        };
    }
    // Children come after their parent in pre-order, so the reverse visits children first.
    for &id in order.iter().rev() {
        let mut h = DefaultHasher::new();
        own[id.0 as usize].hash(&mut h);
        for &c in t.children(id) {
            sub[c.0 as usize].hash(&mut h);
        }
        sub[id.0 as usize] = h.finish();
    }
    Hashes { own, sub, shape }
}

/// Longest middle (product of lengths) aligned by dynamic programming; longer ones are aligned greedily.
const DP_LIMIT: usize = 40_000;

/// Order-preserving pairs of indices of `a` and `b` with equal keys: common prefix and suffix, then an LCS
/// (or a greedy pass for long lists) over the middle.
fn align(a: &[u64], b: &[u64]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut lo = 0;
    while lo < a.len() && lo < b.len() && a[lo] == b[lo] {
        out.push((lo, lo));
        lo += 1;
    }
    let (mut ha, mut hb) = (a.len(), b.len());
    let mut tail = Vec::new();
    while ha > lo && hb > lo && a[ha - 1] == b[hb - 1] {
        ha -= 1;
        hb -= 1;
        tail.push((ha, hb));
    }
    let (ma, mb) = (&a[lo..ha], &b[lo..hb]);
    if !ma.is_empty() && !mb.is_empty() {
        if ma.len() * mb.len() <= DP_LIMIT {
            // Classic LCS table, filled from the end so the walk goes forward.
            let w = mb.len() + 1;
            let mut dp = vec![0u32; (ma.len() + 1) * w];
            for i in (0..ma.len()).rev() {
                for j in (0..mb.len()).rev() {
                    dp[i * w + j] = if ma[i] == mb[j] {
                        dp[(i + 1) * w + j + 1] + 1
                    } else {
                        dp[(i + 1) * w + j].max(dp[i * w + j + 1])
                    };
                }
            }
            let (mut i, mut j) = (0, 0);
            while i < ma.len() && j < mb.len() {
                if ma[i] == mb[j] {
                    out.push((lo + i, lo + j));
                    i += 1;
                    j += 1;
                } else if dp[(i + 1) * w + j] >= dp[i * w + j + 1] {
                    i += 1;
                } else {
                    j += 1;
                }
            }
        } else {
            let mut at: HashMap<u64, VecDeque<usize>> = HashMap::new();
            for (i, k) in ma.iter().enumerate() {
                at.entry(*k).or_default().push_back(i);
            }
            let mut next = 0;
            for (j, k) in mb.iter().enumerate() {
                if let Some(q) = at.get_mut(k) {
                    while q.front().is_some_and(|&i| i < next) {
                        q.pop_front();
                    }
                    if let Some(i) = q.pop_front() {
                        out.push((lo + i, lo + j));
                        next = i + 1;
                    }
                }
            }
        }
    }
    out.extend(tail.into_iter().rev());
    out
}

/// Aligns `a` and `b` by the key levels in turn: each level only pairs what lies in the gaps the previous
/// levels left, so the pairs stay in order.
fn align_levels(a: &[NodeId], b: &[NodeId], levels: &[(&[u64], &[u64])]) -> Vec<(NodeId, NodeId)> {
    let Some(((ka, kb), rest)) = levels.split_first() else {
        return Vec::new();
    };
    let keys_a: Vec<u64> = a.iter().map(|id| ka[id.0 as usize]).collect();
    let keys_b: Vec<u64> = b.iter().map(|id| kb[id.0 as usize]).collect();
    let anchors = align(&keys_a, &keys_b);
    let mut out = Vec::new();
    let (mut pa, mut pb) = (0, 0);
    for &(i, j) in anchors.iter().chain(std::iter::once(&(a.len(), b.len()))) {
        if i > pa && j > pb {
            out.extend(align_levels(&a[pa..i], &b[pb..j], rest));
        }
        if i < a.len() && j < b.len() {
            out.push((a[i], b[j]));
        }
        pa = i + 1;
        pb = j + 1;
    }
    out
}

/// Matches the nodes of `old` with those of `new` (see the module documentation).
pub fn match_trees(old: &Tree, new: &Tree) -> Matching {
    let (ho, hn) = (hashes(old), hashes(new));
    let mut m = Matching::default();
    let mut work: Vec<(NodeId, NodeId)> = Vec::new();
    // Roots: the main root with the main root, named roots by name.
    if let (Some(a), Some(b)) = (old.main_root(), new.main_root()) {
        work.push((a, b));
    }
    let old_named = old.roots_by_name();
    for (name, b) in new.roots_by_name() {
        if let Some(&a) = old_named.get(name) {
            work.push((a, b));
        }
    }
    let levels: [(&[u64], &[u64]); 3] = [
        (&ho.sub, &hn.sub),
        (&ho.own, &hn.own),
        (&ho.shape, &hn.shape),
    ];
    let top_down = |m: &mut Matching, work: &mut Vec<(NodeId, NodeId)>| {
        while let Some((a, b)) = work.pop() {
            if !m.pair(a, b) {
                continue;
            }
            let ca: Vec<NodeId> = old
                .children(a)
                .iter()
                .copied()
                .filter(|c| m.new_of(*c).is_none())
                .collect();
            let cb: Vec<NodeId> = new
                .children(b)
                .iter()
                .copied()
                .filter(|c| m.old_of(*c).is_none())
                .collect();
            work.extend(align_levels(&ca, &cb, &levels));
        }
    };
    top_down(&mut m, &mut work);
    // Bottom-up: an unmatched new subtree equal to an unmatched old one elsewhere was moved there.
    let mut spare: HashMap<u64, VecDeque<NodeId>> = HashMap::new();
    for id in old.all_preorder() {
        if m.new_of(id).is_none() {
            spare
                .entry(ho.sub[id.0 as usize])
                .or_default()
                .push_back(id);
        }
    }
    for b in new.all_preorder() {
        if m.old_of(b).is_some() {
            continue;
        }
        let Some(q) = spare.get_mut(&hn.sub[b.0 as usize]) else {
            continue;
        };
        while q.front().is_some_and(|a| m.new_of(*a).is_some()) {
            q.pop_front();
        }
        if let Some(a) = q.pop_front() {
            m.moved.insert(b);
            work.push((a, b));
            top_down(&mut m, &mut work);
        }
    }
    m
}
