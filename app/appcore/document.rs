//! The document being edited: a scene and a tree, kept in step between the graph and the text.
//!
//! The tree lives in an undoable [`Editor`]; the MDSL text is a view of it. A text edit that parses
//! replaces the tree as one undoable step; one that does not keeps the last good tree and shows the error
//! with its line and column. Graph edits go through the editor and re-print the text. Findings of the
//! verifier are recomputed after every change.

use crate::format::mdsl;
use crate::format::ParseError;
use crate::scene::{validate, Scene, SceneFinding};
use crate::tree::{match_trees, Editor, NodeId, Tree};
use crate::verify::{verify, Finding};
use std::collections::{HashMap, HashSet};
use std::path::PathBuf;
use std::sync::Mutex;

/// A scene plus a tree, with history and findings.
pub struct Document {
    /// The scene (environment, actions, shipped trees).
    pub scene: Scene,
    /// Where the scene was loaded from, if from disk.
    pub scene_dir: Option<PathBuf>,
    /// The tree and its undo history.
    pub editor: Editor,
    /// Where the tree was loaded from or saved to.
    pub tree_path: Option<PathBuf>,
    /// The MDSL text shown in the text editor.
    pub text: String,
    /// The text's parse error, when the text does not parse (the tree keeps its last good version).
    pub text_error: Option<ParseError>,
    /// Verifier findings for the current tree.
    pub findings: Vec<Finding>,
    /// Scene validation findings.
    pub scene_findings: Vec<SceneFinding>,
    /// The tree as it was at the last save (or load), to tell whether there are unsaved changes.
    saved_text: String,
    /// The previous version of the tree, to show what changed (the paper's red dashed lines).
    pub previous: Option<Tree>,
    /// Counts changes of the tree (every edit, text change that parses differently, undo, redo): what
    /// depends on the tree (the run) is rebuilt when it moves, not by hand at each call site.
    pub revision: u64,
    /// The last change marks with the two trees they were computed from: the graph asks every frame.
    marks_cache: Mutex<Option<(Tree, Tree, HashSet<NodeId>)>>,
}

impl Document {
    /// A document over `scene`, with the tree from `tree_text` (or its first shipped tree).
    pub fn new(scene: Scene, scene_dir: Option<PathBuf>, tree_text: Option<String>) -> Document {
        let text = tree_text
            .or_else(|| scene.trees.first().map(|t| t.text.clone()))
            .unwrap_or_else(|| {
                "root {\n    sequence {\n        wait [100]\n    }\n}\n".to_string()
            });
        let (tree, error) = match mdsl::parse(&text) {
            Ok(t) => (t, None),
            Err(e) => (mdsl::parse("root { wait }").expect("valid"), Some(e)),
        };
        let mut doc = Document {
            scene,
            scene_dir,
            editor: Editor::new(tree),
            tree_path: None,
            text: text.clone(),
            text_error: error,
            findings: Vec::new(),
            scene_findings: Vec::new(),
            saved_text: text,
            previous: None,
            revision: 0,
            marks_cache: Mutex::new(None),
        };
        doc.recheck();
        doc
    }

    /// The current tree.
    pub fn tree(&self) -> &Tree {
        self.editor.tree()
    }

    /// Whether the tree differs from what was last saved or loaded.
    pub fn is_dirty(&self) -> bool {
        self.text != self.saved_text
    }

    /// Marks the current text as saved.
    pub fn mark_saved(&mut self) {
        self.saved_text = self.text.clone();
    }

    /// Re-verifies the tree and re-validates the scene.
    pub fn recheck(&mut self) {
        self.findings = verify(
            self.editor.tree(),
            &self.scene.actions,
            &self.scene.environment,
        );
        self.scene_findings = validate(&self.scene.environment);
    }

    /// After a tree change through the editor: re-print the text, re-verify.
    pub fn tree_changed(&mut self) {
        self.revision += 1;
        self.text = mdsl::print(self.editor.tree());
        // Keep positions right for findings: re-parse the printed text so spans match what is shown.
        if let Ok(t) = mdsl::parse(&self.text) {
            self.editor.refresh_spans(&t);
        }
        self.text_error = None;
        self.recheck();
    }

    /// After the user typed in the text editor: parse, and on success replace the tree (undoable).
    pub fn text_changed(&mut self) {
        match mdsl::parse(&self.text) {
            Ok(t) => {
                if !t.same_structure(self.editor.tree()) {
                    self.previous = Some(self.editor.tree().clone());
                    self.editor.replace("edit text", t);
                    self.revision += 1;
                } else {
                    self.editor.refresh_spans(&t);
                }
                self.text_error = None;
                self.recheck();
            }
            Err(e) => self.text_error = Some(e),
        }
    }

    /// Undo the last tree change.
    pub fn undo(&mut self) -> bool {
        let ok = self.editor.undo();
        if ok {
            self.tree_changed();
        }
        ok
    }

    /// Redo the last undone change.
    pub fn redo(&mut self) -> bool {
        let ok = self.editor.redo();
        if ok {
            self.tree_changed();
        }
        ok
    }

    /// Findings by node, for the graph's marks.
    pub fn findings_by_node(&self) -> HashMap<NodeId, String> {
        let mut out: HashMap<NodeId, String> = HashMap::new();
        for f in &self.findings {
            if let Some(n) = f.node {
                out.entry(n)
                    .and_modify(|s| {
                        s.push('\n');
                        s.push_str(&f.message);
                    })
                    .or_insert_with(|| f.message.clone());
            }
        }
        out
    }

    /// Nodes that differ from the previous version (new nodes and nodes whose own content changed).
    pub fn changed_nodes(&self) -> HashSet<NodeId> {
        let Some(prev) = &self.previous else {
            return HashSet::new();
        };
        let cur = self.editor.tree();
        let mut cache = self.marks_cache.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((p, c, marks)) = cache.as_ref() {
            if p == prev && c == cur {
                return marks.clone();
            }
        }
        let marks = changed_between(prev, cur);
        *cache = Some((prev.clone(), cur.clone(), marks.clone()));
        marks
    }

    /// Shows what changed since `old` (an earlier version, for "compare with version N"): the change marks
    /// are recomputed against it by tree matching.
    pub fn compare_with(&mut self, old: Tree) {
        self.previous = Some(old);
    }
}

/// Nodes of `new` that are new or changed since `old`, found by tree matching ([`match_trees`]).
///
/// A node is marked when it matches no node of `old` (it was added), when its own content (kind, call and
/// arguments, attributes) differs from the node it matches, when it was moved (to another parent, or out of
/// order among its siblings) under a parent that itself was there before, or when one of its children was
/// deleted. Inserting one node therefore marks that node only, not its later siblings or its parent; wrapping
/// a node marks the new wrapper only.
pub fn changed_between(old: &Tree, new: &Tree) -> HashSet<NodeId> {
    let m = match_trees(old, new);
    let mut out = HashSet::new();
    for n in new.all_preorder() {
        let Some(o) = m.old_of(n) else {
            out.insert(n);
            continue;
        };
        let (a, b) = (old.node(o), new.node(n));
        let same_here = a.kind.same_value(&b.kind) && a.attrs.same_value(&b.attrs);
        let moved = m.was_moved(n) && b.parent.is_some_and(|p| m.old_of(p).is_some());
        let lost_child = a.children.iter().any(|&c| m.new_of(c).is_none());
        if !same_here || moved || lost_child {
            out.insert(n);
        }
    }
    out
}
