//! The PLAHX benchmark: the paper's four domains, their natural-language tasks, a generator,
//! and importers for the peer data the paper's language comes from.
//!
//! The paper (Appendix A, table "Overview of planning tasks") evaluates on Blocks, Hanoi,
//! Grippers and Rearrangement but publishes no instances. This crate rebuilds the benchmark:
//!
//! - [`Domain`]: the four STRIPS domains (PDDL files embedded in the binary, each with a header
//!   comment on what its predicates mean and how the peer data's steps map onto its actions);
//! - one module per domain ([`blocks`], [`hanoi`], [`grippers`], [`rearrangement`]) holding its
//!   [`Scene`] (the task as structured data), the rendering of a scene into the paper's phrasing,
//!   the parser of that phrasing back into a scene, the scene's ground-truth abstraction Z, the
//!   sampler the generator uses and, for the three SayCanPay domains, the translation of oracle
//!   steps into the domain's actions;
//! - [`saycanpay`]: the reader of SayCanPay episode files (`[Goal]`, `[Initial State]`,
//!   `[Step i]`), and [`import`], which turns each episode into a PDDL problem and a plan and
//!   checks the plan with the core's validator;
//! - [`generate`]: the deterministic, parallel benchmark generator with its statistics;
//! - [`ood`]: loaders for the blocksworld NL/PDDL pairs of PlanBench and LLM+P, material for the
//!   translation stage that lies outside the generator's distribution;
//! - [`measure`]: optimal plan length, |S| and |A| of a task, shared by the generator and the
//!   importer;
//! - [`text`]: the word-level reading of sentences, shared by the parsers.
//!
//! Everything the product needs is in this crate; `../shared` is read by tests only.

#![warn(missing_docs)]

pub mod blocks;
pub mod generate;
pub mod grippers;
pub mod hanoi;
pub mod import;
pub mod measure;
pub mod ood;
pub mod rearrangement;
pub mod saycanpay;
pub mod text;

use plahx_core::abstraction::Abstraction;
use plahx_core::pddl::{parse_domain, Diagnostic, DomainModel, SourceFile, Span};
use rand_chacha::ChaCha8Rng;
use std::sync::OnceLock;

/// One of the paper's four benchmark domains.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Domain {
    /// Blocks World: coloured blocks, a table, one arm.
    Blocks,
    /// Towers of Hanoi (Ravens towers-of-hanoi-seq).
    Hanoi,
    /// Rooms, keys, locked doors (BabyAI pickup).
    Grippers,
    /// Blocks into bowls (Ravens put-block-in-bowl; the paper's Allocation).
    Rearrangement,
}

/// The paper's figures for one domain (Appendix A, table "Overview of planning tasks"; the
/// average |A| is its Table 3, measured during its own search, so only loosely comparable).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperStats {
    /// Number of instances m.
    pub count: usize,
    /// Range of plan lengths.
    pub plan_length: (usize, usize),
    /// Range of |S|.
    pub atoms: (usize, usize),
    /// Average |A| reported in the paper's Table 3.
    pub average_actions: f64,
}

impl Domain {
    /// All four, in the paper's order.
    pub const ALL: [Domain; 4] = [
        Domain::Blocks,
        Domain::Hanoi,
        Domain::Grippers,
        Domain::Rearrangement,
    ];

    /// The PDDL domain name (also the command-line name).
    ///
    /// ```
    /// assert_eq!(plahx_domains::Domain::Hanoi.name(), "hanoi");
    /// ```
    pub fn name(self) -> &'static str {
        match self {
            Domain::Blocks => "blocks",
            Domain::Hanoi => "hanoi",
            Domain::Grippers => "grippers",
            Domain::Rearrangement => "rearrangement",
        }
    }

    /// The domain's PDDL text, with its header comment.
    ///
    /// ```
    /// assert!(plahx_domains::Domain::Blocks.pddl().contains("(:action unstack"));
    /// ```
    pub fn pddl(self) -> &'static str {
        match self {
            Domain::Blocks => include_str!("../pddl/blocks.pddl"),
            Domain::Hanoi => include_str!("../pddl/hanoi.pddl"),
            Domain::Grippers => include_str!("../pddl/grippers.pddl"),
            Domain::Rearrangement => include_str!("../pddl/rearrangement.pddl"),
        }
    }

    /// The checked domain model (parsed once per process).
    ///
    /// ```
    /// let d = plahx_domains::Domain::Grippers.model();
    /// assert!(d.schema_id("toggle").is_some());
    /// ```
    pub fn model(self) -> &'static DomainModel {
        static MODELS: [OnceLock<DomainModel>; 4] = [
            OnceLock::new(),
            OnceLock::new(),
            OnceLock::new(),
            OnceLock::new(),
        ];
        MODELS[self as usize].get_or_init(|| {
            let src = SourceFile::new(format!("{}.pddl", self.name()), self.pddl());
            // The files are part of the crate and covered by its tests.
            parse_domain(&src)
                .unwrap_or_else(|d| panic!("embedded domain {} is invalid: {d}", self.name()))
                .0
        })
    }

    /// The paper's statistics for this domain.
    pub fn paper(self) -> PaperStats {
        let (count, plan_length, atoms, average_actions) = match self {
            Domain::Blocks => (299, (2, 12), (23, 69), 22.6),
            Domain::Hanoi => (757, (1, 3), (65, 132), 42.36),
            Domain::Grippers => (896, (4, 8), (28, 81), 17.93),
            Domain::Rearrangement => (497, (2, 4), (32, 84), 20.89),
        };
        PaperStats {
            count,
            plan_length,
            atoms,
            average_actions,
        }
    }

    /// Parses a task in this domain's phrasing: the goal and the initial observation, each a
    /// span of `src` (errors point into it).
    ///
    /// ```
    /// use plahx_core::pddl::{SourceFile, Span};
    /// use plahx_domains::Domain;
    /// let goal = "Move the gray disk in rod 3.";
    /// let init = "Gray disk on top of blue disk. blue disk in rod 1. \
    ///             The disks can be moved in rod 1, rod 2, rod 3.";
    /// let text = format!("{goal}\n{init}\n");
    /// let src = SourceFile::new("task.txt", text.clone());
    /// let g = Span::new(0, goal.len());
    /// let i = Span::new(goal.len() + 1, text.len() - 1);
    /// let scene = Domain::Hanoi.parse(&src, g, i).unwrap();
    /// let z = scene.abstraction();
    /// assert_eq!(z.goal[0].to_string(), "(on gray-disk rod3)");
    /// ```
    pub fn parse(
        self,
        src: &SourceFile,
        goal: Span,
        init: Span,
    ) -> Result<Box<dyn Scene>, Diagnostic> {
        Ok(match self {
            Domain::Blocks => Box::new(blocks::parse(src, goal, init)?),
            Domain::Hanoi => Box::new(hanoi::parse(src, goal, init)?),
            Domain::Grippers => Box::new(grippers::parse(src, goal, init)?),
            Domain::Rearrangement => Box::new(rearrangement::parse(src, goal, init)?),
        })
    }
}

impl std::fmt::Display for Domain {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Domain {
    type Err = String;
    fn from_str(s: &str) -> Result<Domain, String> {
        Domain::ALL
            .into_iter()
            .find(|d| d.name() == s.trim().to_ascii_lowercase())
            .ok_or_else(|| {
                format!("unknown domain `{s}` (expected blocks, hanoi, grippers or rearrangement)")
            })
    }
}

/// A task in natural language: the goal sentence and the initial observation.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TaskText {
    /// The goal sentence ("Stack 2 rose blocks.").
    pub goal: String,
    /// The initial observation.
    pub init: String,
}

impl TaskText {
    /// The text of `task.txt`: the two parts under SayCanPay's tags, so that the episode reader
    /// reads generated tasks too.
    ///
    /// ```
    /// let t = plahx_domains::TaskText { goal: "Stack 2 rose blocks.".into(), init: "I have …".into() };
    /// assert_eq!(t.file_text(), "[Goal] Stack 2 rose blocks.\n[Initial State] I have …\n");
    /// ```
    pub fn file_text(&self) -> String {
        format!("[Goal] {}\n[Initial State] {}\n", self.goal, self.init)
    }
}

/// One oracle step translated into the domain: the action, or `None` for a step that changes
/// nothing and that the domain has no action for (see the domain's header comment).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MappedStep {
    /// The ground action `(name arg …)`.
    pub action: Option<String>,
    /// Why a step maps to no action.
    pub note: Option<String>,
}

/// A task of one domain as structured data: what the natural language says, independent of
/// how it was phrased.
pub trait Scene: Send + Sync + std::fmt::Debug {
    /// The ground-truth abstraction Z (objects, initial atoms, goal atoms) in a canonical
    /// order, so that two phrasings of one task give identical Z texts.
    fn abstraction(&self) -> Abstraction;

    /// Renders the task in the paper's phrasing, varied by `rng` (object order, sentence
    /// order, alternative wordings) the way the peer data varies.
    fn render(&self, rng: &mut ChaCha8Rng) -> TaskText;

    /// Whether the episode's closing "done …" step stands for an action; the importer then
    /// passes it to [`Scene::translate`] as the last step. No by default.
    fn done_is_an_action(&self) -> bool {
        false
    }

    /// Translates oracle steps (each a span of `src`, the text after `[Step i]`) into this
    /// domain's actions, tracking the state from the scene's initial state. An error points at
    /// the step it cannot translate.
    fn translate(&self, src: &SourceFile, steps: &[Span]) -> Result<Vec<MappedStep>, Diagnostic> {
        match steps.first() {
            None => Ok(Vec::new()),
            Some(&s) => Err(src.error(s, "this domain has no language of oracle steps")),
        }
    }
}

#[cfg(test)]
mod tests;
