//! Rearrangement (the paper's Allocation): Ravens put-block-in-bowl as SayCanPay phrases it.
//!
//! The episodes read "put the blue blocks in gray bowls." / "There is a gray bowl 1, gray bowl
//! 2, blue block 1, blue block 2, red block 1, green bowl 1, orange bowl 1, yellow block 1." and
//! step "put blue block 1 in gray bowl 2.". The goal holds when every block of the first colour
//! is in some bowl of the second; bowls take more than one block (episodes place a second
//! block into a bowl that holds one and count it as done). The simulator's oracle sometimes
//! fails physically and retries, or moves a placed block on; symbolically every step succeeds,
//! so a step maps to `put` (from the table) or `move` (from the bowl the block is in, possibly
//! the same bowl).

use crate::text::{capitalize, natural_cmp, pddl_name, sort_literals, split, Phrase};
use crate::{MappedStep, Scene as SceneTrait, TaskText};
use plahx_core::abstraction::{Abstraction, Literal, TypedObject};
use plahx_core::pddl::{Diagnostic, SourceFile, Span};
use rand::seq::SliceRandom;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// A block or a bowl.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Kind {
    /// A block, moved into bowls.
    Block,
    /// A bowl, fixed.
    Bowl,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Block => "block",
            Kind::Bowl => "bowl",
        }
    }
}

/// One object of the scene: "blue block 1".
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Thing {
    /// The colour word(s), lower-cased.
    pub colour: String,
    /// Block or bowl.
    pub kind: Kind,
    /// Its number among the things of its colour and kind.
    pub number: u32,
}

impl Thing {
    /// The PDDL object: `blue-block-1`.
    pub fn name(&self) -> String {
        format!(
            "{}-{}-{}",
            pddl_name(&self.colour),
            self.kind.name(),
            self.number
        )
    }
}

/// A Rearrangement task: all blocks start on the table.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Scene {
    /// The objects, in the order the observation lists them.
    pub things: Vec<Thing>,
    /// The colour of the blocks to place and of the bowls to place them in.
    pub goal: (String, String),
}

/// The canonical order of Z's literals.
const ORDER: &[&str] = &["on-table", "in", "in-colour", "bowl-colour"];

impl SceneTrait for Scene {
    fn abstraction(&self) -> Abstraction {
        let mut z = Abstraction::default();
        let mut colours: Vec<String> = Vec::new();
        for kind in [Kind::Block, Kind::Bowl] {
            let mut v: Vec<String> = self
                .things
                .iter()
                .filter(|t| t.kind == kind)
                .map(Thing::name)
                .collect();
            v.sort_by(|a, b| natural_cmp(a, b));
            for n in v {
                z.objects.push(TypedObject {
                    name: n,
                    ty: kind.name().into(),
                });
            }
        }
        for t in self.things.iter().filter(|t| t.kind == Kind::Bowl) {
            colours.push(pddl_name(&t.colour));
        }
        colours.sort();
        colours.dedup();
        for c in colours {
            z.objects.push(TypedObject {
                name: c,
                ty: "colour".into(),
            });
        }
        let mut init = Vec::new();
        for t in &self.things {
            match t.kind {
                Kind::Block => init.push(Literal::atom("on-table", &[&t.name()])),
                Kind::Bowl => init.push(Literal::atom(
                    "bowl-colour",
                    &[&t.name(), &pddl_name(&t.colour)],
                )),
            }
        }
        sort_literals(&mut init, ORDER);
        z.init = init;
        let mut goal: Vec<Literal> = self
            .things
            .iter()
            .filter(|t| t.kind == Kind::Block && t.colour == self.goal.0)
            .map(|t| Literal::atom("in-colour", &[&t.name(), &pddl_name(&self.goal.1)]))
            .collect();
        sort_literals(&mut goal, ORDER);
        z.goal = goal;
        z
    }

    fn render(&self, rng: &mut ChaCha8Rng) -> TaskText {
        let goal = format!("put the {} blocks in {} bowls.", self.goal.0, self.goal.1);
        let goal = if rng.gen_bool(0.3) {
            capitalize(&goal)
        } else {
            goal
        };
        let mut things: Vec<String> = self
            .things
            .iter()
            .map(|t| format!("{} {} {}", t.colour, t.kind.name(), t.number))
            .collect();
        if rng.gen_bool(0.4) {
            things.shuffle(rng);
        }
        let article = if things
            .first()
            .is_some_and(|t| t.starts_with(['a', 'e', 'i', 'o', 'u']))
        {
            "an"
        } else {
            "a"
        };
        TaskText {
            goal,
            init: format!("There is {article} {}.", things.join(", ")),
        }
    }

    fn translate(&self, src: &SourceFile, steps: &[Span]) -> Result<Vec<MappedStep>, Diagnostic> {
        // Where each block is: None on the table, Some(bowl index) in a bowl.
        let mut in_bowl: Vec<Option<usize>> = vec![None; self.things.len()];
        let mut out = Vec::new();
        for &span in steps {
            let parts = split(src, span, &['.']);
            let [s] = parts.as_slice() else {
                return Err(src.error(
                    span,
                    "expected one step such as `put blue block 1 in gray bowl 2.`",
                ));
            };
            let Some(c) = [
                "put the * in the *",
                "put * in the *",
                "put the * in *",
                "put * in *",
                "put * into *",
            ]
            .iter()
            .find_map(|p| s.matches(p)) else {
                return Err(src.error(
                    s.span,
                    format!(
                        "expected a step such as `put blue block 1 in gray bowl 2.`, found `{}`",
                        s.text()
                    ),
                ));
            };
            let b = self.find(src, &c[0], Kind::Block)?;
            let w = self.find(src, &c[1], Kind::Bowl)?;
            let (block, bowl) = (&self.things[b], &self.things[w]);
            let action = match in_bowl[b] {
                None => format!(
                    "(put {} {} {})",
                    block.name(),
                    bowl.name(),
                    pddl_name(&bowl.colour)
                ),
                Some(f) => {
                    let from = &self.things[f];
                    format!(
                        "(move {} {} {} {} {})",
                        block.name(),
                        from.name(),
                        pddl_name(&from.colour),
                        bowl.name(),
                        pddl_name(&bowl.colour)
                    )
                }
            };
            in_bowl[b] = Some(w);
            out.push(MappedStep {
                action: Some(action),
                note: None,
            });
        }
        Ok(out)
    }
}

impl Scene {
    fn find(&self, src: &SourceFile, p: &Phrase, kind: Kind) -> Result<usize, Diagnostic> {
        let t = parse_thing(src, &p.without_article())?;
        if t.kind != kind {
            return Err(src.error(
                p.span,
                format!("expected a {}, found `{}`", kind.name(), p.text()),
            ));
        }
        self.things
            .iter()
            .position(|x| *x == t)
            .ok_or_else(|| src.error(p.span, format!("there is no {}", p.text())))
    }
}

/// `colour… block|bowl N`.
fn parse_thing(src: &SourceFile, p: &Phrase) -> Result<Thing, Diagnostic> {
    let n = p.len();
    if n < 3 {
        return Err(src.error(
            p.span,
            format!(
                "expected an object such as `blue block 1`, found `{}`",
                p.text()
            ),
        ));
    }
    let kind = match p.words[n - 2].text.as_str() {
        "block" => Kind::Block,
        "bowl" => Kind::Bowl,
        other => {
            return Err(src.error(
                p.words[n - 2].span,
                format!("unknown kind of object `{other}` (expected block or bowl)"),
            ))
        }
    };
    let number = p.slice(n - 1, n).number(src, kind.name())?;
    Ok(Thing {
        colour: p.slice(0, n - 2).text(),
        kind,
        number,
    })
}

/// Parses a Rearrangement task in SayCanPay's phrasing.
///
/// ```
/// use plahx_core::pddl::{SourceFile, Span};
/// let text = "put the blue blocks in gray bowls.\nThere is a gray bowl 1, blue block 1, \
///             blue block 2, red block 1, green bowl 1.";
/// let src = SourceFile::new("task.txt", text);
/// let cut = text.find('\n').unwrap();
/// let s = plahx_domains::rearrangement::parse(&src, Span::new(0, cut), Span::new(cut + 1, text.len())).unwrap();
/// assert_eq!(s.things.len(), 5);
/// assert_eq!(s.goal, ("blue".to_string(), "gray".to_string()));
/// ```
pub fn parse(src: &SourceFile, goal: Span, init: Span) -> Result<Scene, Diagnostic> {
    let mut things: Vec<Thing> = Vec::new();
    let sentences = split(src, init, &['.']);
    for s in &sentences {
        let Some(c) = ["there is a *", "there is an *", "there are *", "there is *"]
            .iter()
            .find_map(|p| s.matches(p))
        else {
            return Err(src.error(
                s.span,
                format!("expected `There is a …`, found `{}`", s.text()),
            ));
        };
        for item in c[0].split_at_words(&[",", "and"]) {
            let t = parse_thing(src, &item.without_article())?;
            if things.contains(&t) {
                return Err(src.error(item.span, format!("`{}` is listed twice", item.text())));
            }
            things.push(t);
        }
    }
    let gp = split(src, goal, &['.']);
    let [g] = gp.as_slice() else {
        return Err(src.error(
            goal,
            "expected a goal such as `put the blue blocks in gray bowls.`",
        ));
    };
    let Some(c) = [
        "put the * blocks in * bowls",
        "put the * blocks in the * bowls",
        "put the * blocks into * bowls",
        "put all * blocks in * bowls",
        "put * blocks in * bowls",
        "put the * block in * bowl",
        "put the * block in a * bowl",
    ]
    .iter()
    .find_map(|p| g.matches(p)) else {
        return Err(src.error(
            g.span,
            "expected a goal such as `put the blue blocks in gray bowls.`",
        ));
    };
    let (bc, wc) = (c[0].text(), c[1].text());
    if !things
        .iter()
        .any(|t| t.kind == Kind::Block && t.colour == bc)
    {
        return Err(src.error(c[0].span, format!("the observation has no {bc} block")));
    }
    if !things
        .iter()
        .any(|t| t.kind == Kind::Bowl && t.colour == wc)
    {
        return Err(src.error(c[1].span, format!("the observation has no {wc} bowl")));
    }
    Ok(Scene {
        things,
        goal: (bc, wc),
    })
}

/// Parameters of the Rearrangement sampler.
#[derive(Clone, Debug)]
pub struct SampleConfig {
    /// Weights of 2, 3 and 4 blocks to place (the episodes: 520, 190 and 47 of 757).
    pub targets: [f64; 3],
    /// Largest number of target bowls (at least as many as target blocks, as in the episodes).
    pub max_bowls: u32,
    /// Number of distractor blocks and bowls of other colours, inclusive range.
    pub distractors: (usize, usize),
}

impl Default for SampleConfig {
    /// Near the episodes' proportions: 2–4 blocks (fewer of 4, though less skewed than the
    /// episodes), as many to 4 bowls, three or four distractors (the episodes: always four).
    fn default() -> Self {
        SampleConfig {
            targets: [0.45, 0.35, 0.2],
            max_bowls: 4,
            distractors: (3, 4),
        }
    }
}

/// Samples a task in the episodes' layout: target bowls, target blocks, then distractors of
/// distinct other colours (bowls or blocks).
pub fn sample(rng: &mut ChaCha8Rng, cfg: &SampleConfig) -> Scene {
    let total: f64 = cfg.targets.iter().sum();
    let mut x = rng.gen_range(0.0..total.max(f64::MIN_POSITIVE));
    let mut k = 2;
    while k < 4 && x >= cfg.targets[k as usize - 2] {
        x -= cfg.targets[k as usize - 2];
        k += 1;
    }
    let bowls = rng.gen_range(k..=cfg.max_bowls.max(k));
    let mut palette: Vec<&str> = crate::text::colours::RAVENS.to_vec();
    palette.shuffle(rng);
    let (bc, wc) = (palette[0].to_string(), palette[1].to_string());
    let mut things = Vec::new();
    for i in 1..=bowls {
        things.push(Thing {
            colour: wc.clone(),
            kind: Kind::Bowl,
            number: i,
        });
    }
    for i in 1..=k {
        things.push(Thing {
            colour: bc.clone(),
            kind: Kind::Block,
            number: i,
        });
    }
    let d = rng
        .gen_range(cfg.distractors.0..=cfg.distractors.1)
        .min(palette.len() - 2);
    let mut others: Vec<&str> = palette[2..2 + d].to_vec();
    // The episodes list distractors in Ravens' colour order.
    others.sort_by_key(|c| crate::text::colours::RAVENS.iter().position(|x| x == c));
    for c in others {
        let kind = if rng.gen_bool(0.5) {
            Kind::Block
        } else {
            Kind::Bowl
        };
        things.push(Thing {
            colour: c.to_string(),
            kind,
            number: 1,
        });
    }
    Scene {
        things,
        goal: (bc, wc),
    }
}
