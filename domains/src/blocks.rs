//! Blocks: coloured blocks on a table, one arm; the task "Stack 2 rose blocks.".
//!
//! The paper's only example is "Stack 2 rose blocks." with the observation "I have 2 rose
//! blocks (b1, b2) and other blocks. Block b1 is on the table. Block b2 is on the table." (the
//! colour words are GemBench's, after RLBench). "Stack" names no order, and STRIPS goals cannot
//! say "in some order", so the benchmark fixes one convention and states it in the generated
//! wordings that spell it out: the tower is built in the order the observation lists the
//! blocks, the first at the bottom (`(b1, b2)` → `(on b2 b1)`). The bottom block need not stand
//! on the table.
//!
//! No peer data exists for this domain, so the phrasing varies within a small set of wordings
//! (goal: four; introduction: three; position sentences in any order, "on" or "on top of", an
//! optional sentence on the arm) around the paper's, and the content varies freely: number of
//! blocks, colour, names, initial towers.

use crate::text::{natural_cmp, pddl_name, sort_literals, split, Phrase};
use crate::{Scene as SceneTrait, TaskText};
use plahx_core::abstraction::{Abstraction, Literal, TypedObject};
use plahx_core::pddl::{Diagnostic, SourceFile, Span};
use rand::seq::SliceRandom;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;

/// A Blocks task.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Scene {
    /// The colour of the blocks to stack.
    pub colour: String,
    /// The blocks to stack, bottom first.
    pub targets: Vec<String>,
    /// The initial towers, each bottom first; together they hold every block once.
    pub towers: Vec<Vec<String>>,
}

const NUMBER_WORDS: [&str; 13] = [
    "zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
    "eleven", "twelve",
];

fn number_word(n: usize) -> String {
    NUMBER_WORDS
        .get(n)
        .map(|s| s.to_string())
        .unwrap_or_else(|| n.to_string())
}

fn parse_count(p: &Phrase) -> Option<usize> {
    let w = p.words.first()?;
    w.text
        .parse::<usize>()
        .ok()
        .or_else(|| NUMBER_WORDS.iter().position(|n| *n == w.text))
}

impl Scene {
    fn blocks(&self) -> Vec<&String> {
        let mut v: Vec<&String> = self.towers.iter().flatten().collect();
        v.sort_by(|a, b| natural_cmp(a, b));
        v
    }
}

impl SceneTrait for Scene {
    fn abstraction(&self) -> Abstraction {
        let mut z = Abstraction::default();
        for b in self.blocks() {
            z.objects.push(TypedObject {
                name: pddl_name(b),
                ty: "block".into(),
            });
        }
        let mut init = Vec::new();
        for t in &self.towers {
            init.push(Literal::atom("ontable", &[&pddl_name(&t[0])]));
            for w in t.windows(2) {
                init.push(Literal::atom("on", &[&pddl_name(&w[1]), &pddl_name(&w[0])]));
            }
            init.push(Literal::atom(
                "clear",
                &[&pddl_name(t.last().expect("towers are non-empty"))],
            ));
        }
        init.push(Literal::atom("handempty", &[]));
        z.init = init;
        sort_literals(
            &mut z.init,
            &["on", "ontable", "clear", "holding", "handempty"],
        );
        z.goal = self
            .targets
            .windows(2)
            .map(|w| Literal::atom("on", &[&pddl_name(&w[1]), &pddl_name(&w[0])]))
            .collect();
        z
    }

    fn render(&self, rng: &mut ChaCha8Rng) -> TaskText {
        let k = self.targets.len();
        let count = if rng.gen_bool(0.15) {
            number_word(k)
        } else {
            k.to_string()
        };
        let c = &self.colour;
        let (first, last) = (&self.targets[0], &self.targets[k - 1]);
        let goal = match rng.gen_range(0..4) {
            0 => format!("Stack {count} {c} blocks."),
            1 => format!("Stack the {count} {c} blocks."),
            2 => format!(
                "Stack {count} {c} blocks, from {first} at the bottom to {last} at the top."
            ),
            _ => format!("Build a tower of the {count} {c} blocks with {first} at the bottom."),
        };
        let n = self.towers.iter().map(Vec::len).sum::<usize>();
        let m = n - k;
        let list = self.targets.join(", ");
        let mut sentences = Vec::new();
        sentences.push(match (m, rng.gen_range(0..3)) {
            (0, 0 | 1) => format!("I have {count} {c} blocks ({list})."),
            (0, _) => format!("There are {count} {c} blocks ({list})."),
            (_, 0) => format!("I have {count} {c} blocks ({list}) and other blocks."),
            (_, 1) => format!("I have {count} {c} blocks ({list}) and {m} other blocks."),
            (_, _) => format!(
                "There are {count} {c} blocks ({list}) and {m} {} of other colours.",
                if m == 1 { "block" } else { "blocks" }
            ),
        });
        let mut positions = Vec::new();
        let on_top = rng.gen_bool(0.3);
        for t in &self.towers {
            positions.push(format!("Block {} is on the table.", t[0]));
            for w in t.windows(2) {
                if on_top {
                    positions.push(format!("Block {} is on top of block {}.", w[1], w[0]));
                } else {
                    positions.push(format!("Block {} is on block {}.", w[1], w[0]));
                }
            }
        }
        if rng.gen_bool(0.5) {
            positions.shuffle(rng);
        }
        sentences.extend(positions);
        if rng.gen_bool(0.3) {
            sentences.push("The arm is empty.".into());
        }
        TaskText {
            goal,
            init: sentences.join(" "),
        }
    }
}

/// What a position sentence says.
enum Position {
    Table,
    On(String),
}

/// Parses a Blocks task in the benchmark's phrasing.
///
/// ```
/// use plahx_core::pddl::{SourceFile, Span};
/// let text = "Stack 2 rose blocks.\nI have 2 rose blocks (b1, b2) and other blocks. \
///             Block b1 is on the table. Block b2 is on the table. Block b3 is on block b1.";
/// let src = SourceFile::new("task.txt", text);
/// let cut = text.find('\n').unwrap();
/// let s = plahx_domains::blocks::parse(&src, Span::new(0, cut), Span::new(cut + 1, text.len())).unwrap();
/// assert_eq!(s.targets, ["b1", "b2"]);
/// assert_eq!(s.towers, vec![vec!["b1".to_string(), "b3".into()], vec!["b2".into()]]);
/// ```
pub fn parse(src: &SourceFile, goal: Span, init: Span) -> Result<Scene, Diagnostic> {
    let g = split(src, goal, &['.']);
    let [g] = g.as_slice() else {
        return Err(src.error(
            goal,
            "expected the goal as one sentence, such as `Stack 2 rose blocks.`",
        ));
    };
    let goal_patterns = [
        "stack * blocks , from * at the bottom to * at the top",
        "build a tower of the * blocks with * at the bottom",
        "build a tower of * blocks with * at the bottom",
        "build a tower of the * blocks",
        "build a tower of * blocks",
        "stack the * blocks",
        "stack * blocks",
    ];
    let Some(caps) = goal_patterns.iter().find_map(|p| g.matches(p)) else {
        return Err(src.error(g.span, "expected a goal such as `Stack 2 rose blocks.`"));
    };
    let (count, colour) = count_and_colour(src, &caps[0])?;
    let bottom_hint = caps.get(1).map(|p| (p.text(), p.span));
    let top_hint = caps.get(2).map(|p| (p.text(), p.span));

    let mut targets: Option<(Vec<String>, Span)> = None;
    let mut obs_colour: Option<(String, usize, Span)> = None;
    let mut positions: BTreeMap<String, (Position, Span)> = BTreeMap::new();
    for s in split(src, init, &['.']) {
        let intro = [
            "i have * blocks ( * ) and other blocks",
            "i have * blocks ( * ) and * other blocks",
            "i have * blocks ( * ) and * other block",
            "there are * blocks ( * ) and * blocks of other colours",
            "there are * blocks ( * ) and * block of other colours",
            "there are * blocks ( * ) and * blocks of other colors",
            "i have * blocks ( * )",
            "there are * blocks ( * )",
        ];
        if let Some(c) = intro.iter().find_map(|p| s.matches(p)) {
            let (k, col) = count_and_colour(src, &c[0])?;
            let names: Vec<String> = c[1]
                .split_at_words(&[","])
                .iter()
                .map(|p| p.text())
                .collect();
            if names.len() != k {
                return Err(src.error(
                    c[1].span,
                    format!(
                        "the observation names {} blocks but counts {k}",
                        names.len()
                    ),
                ));
            }
            obs_colour = Some((col, k, c[0].span));
            targets = Some((names, c[1].span));
            continue;
        }
        if let Some(c) = s.matches("block * is on the table") {
            add_position(src, &mut positions, &c[0], Position::Table)?;
        } else if let Some(c) = s
            .matches("block * is on top of block *")
            .or_else(|| s.matches("block * is on block *"))
        {
            add_position(src, &mut positions, &c[0], Position::On(c[1].text()))?;
        } else if s.matches("block * is clear").is_some()
            || [
                "the arm is empty",
                "my arm is empty",
                "the hand is empty",
                "your arm is empty",
            ]
            .iter()
            .any(|p| s.matches(p).is_some())
        {
            // Implied by the positions (the arm is empty at the start of every task).
        } else {
            return Err(src.error(s.span, format!("unrecognised sentence `{}`", s.text())));
        }
    }
    let Some((targets, list_span)) = targets else {
        return Err(src.error(init, "the observation does not list the blocks to stack, as in `I have 2 rose blocks (b1, b2)`"));
    };
    if let Some((col, k, span)) = obs_colour {
        if col != colour || k != count {
            return Err(src.error(
                span,
                format!("the goal asks for {count} {colour} blocks but the observation has {k} {col} blocks"),
            ));
        }
    }
    if let Some((b, span)) = bottom_hint {
        if b != targets[0] {
            return Err(src.error(
                span,
                format!(
                    "the goal puts {b} at the bottom but the observation lists {} first",
                    targets[0]
                ),
            ));
        }
    }
    if let Some((t, span)) = top_hint {
        if Some(&t) != targets.last() {
            return Err(src.error(
                span,
                format!("the goal puts {t} at the top but the observation lists it elsewhere"),
            ));
        }
    }
    if targets.len() < 2 {
        return Err(src.error(list_span, "a tower needs at least two blocks"));
    }
    for t in &targets {
        if !positions.contains_key(t) {
            return Err(src.error(
                list_span,
                format!("block {t} has no position in the observation"),
            ));
        }
        if targets.iter().filter(|x| *x == t).count() > 1 {
            return Err(src.error(list_span, format!("block {t} is listed twice")));
        }
    }
    let towers = build_towers(src, &positions)?;
    Ok(Scene {
        colour,
        targets,
        towers,
    })
}

fn count_and_colour(src: &SourceFile, p: &Phrase) -> Result<(usize, String), Diagnostic> {
    let Some(k) = parse_count(p) else {
        return Err(src.error(
            p.span,
            format!(
                "expected a number of blocks and a colour, found `{}`",
                p.text()
            ),
        ));
    };
    if p.len() < 2 {
        return Err(src.error(
            p.span,
            "expected the colour of the blocks after their number",
        ));
    }
    Ok((k, p.slice(1, p.len()).text()))
}

fn add_position(
    src: &SourceFile,
    positions: &mut BTreeMap<String, (Position, Span)>,
    block: &Phrase,
    pos: Position,
) -> Result<(), Diagnostic> {
    let name = block.text();
    if block.len() != 1 {
        return Err(src.error(block.span, format!("expected a block name, found `{name}`")));
    }
    if positions.insert(name.clone(), (pos, block.span)).is_some() {
        return Err(src.error(block.span, format!("block {name} is given two positions")));
    }
    Ok(())
}

fn build_towers(
    src: &SourceFile,
    positions: &BTreeMap<String, (Position, Span)>,
) -> Result<Vec<Vec<String>>, Diagnostic> {
    let mut above: BTreeMap<&str, (&str, Span)> = BTreeMap::new();
    for (b, (p, span)) in positions {
        if let Position::On(under) = p {
            if !positions.contains_key(under) {
                return Err(src.error(
                    *span,
                    format!("block {b} is on {under}, which has no position"),
                ));
            }
            if under == b {
                return Err(src.error(*span, format!("block {b} cannot be on itself")));
            }
            if let Some((other, _)) = above.insert(under.as_str(), (b.as_str(), *span)) {
                return Err(src.error(*span, format!("blocks {other} and {b} are both on {under}")));
            }
        }
    }
    let mut bottoms: Vec<&String> = positions
        .iter()
        .filter(|(_, (p, _))| matches!(p, Position::Table))
        .map(|(b, _)| b)
        .collect();
    bottoms.sort_by(|a, b| natural_cmp(a, b));
    let mut towers = Vec::new();
    let mut placed = 0;
    for b in bottoms {
        let mut t = vec![b.clone()];
        while let Some((next, _)) = above.get(t.last().expect("non-empty").as_str()) {
            t.push(next.to_string());
        }
        placed += t.len();
        towers.push(t);
    }
    if placed != positions.len() {
        let (b, (_, span)) = positions
            .iter()
            .find(|(b, _)| !towers.iter().flatten().any(|x| x == *b))
            .expect("some block is not in a tower");
        return Err(src.error(
            *span,
            format!("block {b} is in a cycle of blocks on blocks, not on the table"),
        ));
    }
    Ok(towers)
}

/// Parameters of the Blocks sampler.
#[derive(Clone, Debug)]
pub struct SampleConfig {
    /// Total number of blocks, inclusive range.
    pub blocks: (usize, usize),
    /// Number of blocks to stack, inclusive range (capped by the total).
    pub targets: (usize, usize),
}

impl Default for SampleConfig {
    /// 4–6 blocks, 2–4 of them to stack: |S| = n² + 3n + 1 is 29–55, the paper's 23–69.
    fn default() -> Self {
        SampleConfig {
            blocks: (4, 6),
            targets: (2, 4),
        }
    }
}

/// Samples a random task: names b1…bn over a random placement of towers, targets of one
/// colour, listed in name order most of the time.
pub fn sample(rng: &mut ChaCha8Rng, cfg: &SampleConfig) -> Scene {
    let n = rng.gen_range(cfg.blocks.0..=cfg.blocks.1);
    let k = rng.gen_range(cfg.targets.0..=cfg.targets.1.min(n));
    let mut names: Vec<String> = (1..=n).map(|i| format!("b{i}")).collect();
    let colour = crate::text::colours::RLBENCH
        .choose(rng)
        .expect("non-empty")
        .to_string();
    // Which blocks are targets: the paper's example has b1, b2; vary it.
    let mut targets: Vec<String> = if rng.gen_bool(0.5) {
        names[..k].to_vec()
    } else {
        let mut t: Vec<String> = names.choose_multiple(rng, k).cloned().collect();
        t.sort_by(|a, b| natural_cmp(a, b));
        t
    };
    if rng.gen_bool(0.3) {
        targets.shuffle(rng);
    }
    names.shuffle(rng);
    let mut towers: Vec<Vec<String>> = Vec::new();
    for b in names {
        match towers.last_mut() {
            Some(t) if rng.gen_bool(0.55) => t.push(b),
            _ => towers.push(vec![b]),
        }
    }
    Scene {
        colour,
        targets,
        towers,
    }
}
