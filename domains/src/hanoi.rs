//! Hanoi: disks named by colour on numbered rods (Ravens towers-of-hanoi-seq, as SayCanPay
//! phrases it).
//!
//! The episodes read "move the gray disk in rod 3." / "gray disk on top of blue disk. blue disk
//! in rod 1. The disks can be moved in rod 1, rod 2, rod 3." and step "put gray disk in rod 3.".
//! "in rod N" means *directly* on the rod: the episodes' observations say "red disk not in rod
//! 2. red disk on top of yellow disk." when a disk moves from a rod onto a disk, and every goal
//! disk ends on an empty rod. Ravens sizes its disks by the initial stacking, so a disk is
//! smaller than each disk below it in its initial tower (and than every rod); disks in
//! different initial towers are not comparable and never stack.
//!
//! Oracle steps: "put X disk in rod N." moves X from whatever it rests on to the top of rod N.
//! The simulator sometimes drops a disk back and retries; a retry that puts a disk on the rod
//! whose top it already is changes nothing and maps to no action (the domain has none for it).

use crate::text::{capitalize, natural_cmp, pddl_name, split, Phrase};
use crate::{MappedStep, Scene as SceneTrait, TaskText};
use plahx_core::abstraction::{Abstraction, Literal, TypedObject};
use plahx_core::pddl::{Diagnostic, SourceFile, Span};
use rand::seq::SliceRandom;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// What a disk rests on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Support {
    /// Directly on rod N.
    Rod(u32),
    /// On the disk with this index.
    Disk(usize),
}

/// A Hanoi task.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Scene {
    /// Disk colours; a disk's index is its identity.
    pub disks: Vec<String>,
    /// What each disk rests on initially.
    pub on: Vec<Support>,
    /// The rods, ascending.
    pub rods: Vec<u32>,
    /// The disk to move and the rod it must end directly on.
    pub goal: (usize, u32),
}

/// The PDDL object of a disk colour.
pub fn disk_name(colour: &str) -> String {
    format!("{}-disk", pddl_name(colour))
}

/// The PDDL object of rod `n`.
pub fn rod_name(n: u32) -> String {
    format!("rod{n}")
}

impl Scene {
    fn support_name(&self, s: Support) -> String {
        match s {
            Support::Rod(r) => rod_name(r),
            Support::Disk(d) => disk_name(&self.disks[d]),
        }
    }

    /// The disks below `d`, nearest first.
    fn below(&self, on: &[Support], d: usize) -> Vec<usize> {
        let mut out = Vec::new();
        let mut cur = on[d];
        while let Support::Disk(x) = cur {
            out.push(x);
            cur = on[x];
        }
        out
    }

    /// The towers, each bottom first, with their rods, in rod order.
    fn towers(&self, on: &[Support]) -> Vec<(u32, Vec<usize>)> {
        let mut out = Vec::new();
        for &r in &self.rods {
            let mut t = Vec::new();
            let mut cur = Support::Rod(r);
            while let Some(d) = (0..self.disks.len()).find(|&d| on[d] == cur) {
                t.push(d);
                cur = Support::Disk(d);
            }
            if !t.is_empty() {
                out.push((r, t));
            }
        }
        out
    }

    /// The topmost disk of rod `r` under `on`, if any.
    fn top_of(&self, on: &[Support], r: u32) -> Option<usize> {
        self.towers(on)
            .into_iter()
            .find(|(rod, _)| *rod == r)
            .and_then(|(_, t)| t.last().copied())
    }
}

impl SceneTrait for Scene {
    fn abstraction(&self) -> Abstraction {
        let mut z = Abstraction::default();
        let mut disks: Vec<String> = self.disks.iter().map(|c| disk_name(c)).collect();
        disks.sort_by(|a, b| natural_cmp(a, b));
        for d in disks {
            z.objects.push(TypedObject {
                name: d,
                ty: "disk".into(),
            });
        }
        for &r in &self.rods {
            z.objects.push(TypedObject {
                name: rod_name(r),
                ty: "rod".into(),
            });
        }
        let mut on = Vec::new();
        let mut clear = Vec::new();
        let mut smaller = Vec::new();
        for d in 0..self.disks.len() {
            on.push(Literal::atom(
                "on",
                &[&disk_name(&self.disks[d]), &self.support_name(self.on[d])],
            ));
            if !self.on.contains(&Support::Disk(d)) {
                clear.push(Literal::atom("clear", &[&disk_name(&self.disks[d])]));
            }
            for x in self.below(&self.on, d) {
                smaller.push(Literal::atom(
                    "smaller",
                    &[&disk_name(&self.disks[d]), &disk_name(&self.disks[x])],
                ));
            }
            for &r in &self.rods {
                smaller.push(Literal::atom(
                    "smaller",
                    &[&disk_name(&self.disks[d]), &rod_name(r)],
                ));
            }
        }
        for &r in &self.rods {
            if !self.on.contains(&Support::Rod(r)) {
                clear.push(Literal::atom("clear", &[&rod_name(r)]));
            }
        }
        for v in [&mut on, &mut clear, &mut smaller] {
            v.sort_by(|a, b| {
                natural_cmp(&a.args[0], &b.args[0]).then_with(|| {
                    natural_cmp(
                        a.args.get(1).map_or("", String::as_str),
                        b.args.get(1).map_or("", String::as_str),
                    )
                })
            });
        }
        z.init = on.into_iter().chain(clear).chain(smaller).collect();
        let (d, r) = self.goal;
        z.goal = vec![Literal::atom(
            "on",
            &[&disk_name(&self.disks[d]), &rod_name(r)],
        )];
        z
    }

    fn render(&self, rng: &mut ChaCha8Rng) -> TaskText {
        let cap = |s: String, up: bool| if up { capitalize(&s) } else { s };
        let upper = rng.gen_bool(0.4);
        let (d, r) = self.goal;
        let goal = cap(
            format!("move the {} disk in rod {r}.", self.disks[d]),
            upper,
        );
        let mut sentences = Vec::new();
        for (rod, t) in self.towers(&self.on) {
            let mut chain = Vec::new();
            for w in t.windows(2).rev() {
                chain.push(format!(
                    "{} disk on top of {} disk.",
                    self.disks[w[1]], self.disks[w[0]]
                ));
            }
            chain.push(format!("{} disk in rod {rod}.", self.disks[t[0]]));
            sentences.extend(chain);
        }
        if rng.gen_bool(0.25) {
            sentences.shuffle(rng);
        }
        if upper {
            // The paper's example capitalises only the first sentence.
            if let Some(first) = sentences.first_mut() {
                *first = capitalize(first);
            }
        }
        let rods: Vec<String> = self.rods.iter().map(|r| format!("rod {r}")).collect();
        sentences.push(format!("The disks can be moved in {}.", rods.join(", ")));
        TaskText {
            goal,
            init: sentences.join(" "),
        }
    }

    fn translate(&self, src: &SourceFile, steps: &[Span]) -> Result<Vec<MappedStep>, Diagnostic> {
        let mut on = self.on.clone();
        let mut out = Vec::new();
        for &span in steps {
            let s = one_sentence(src, span, "a step such as `put red disk in rod 2.`")?;
            let Some(c) = [
                "put * disk in rod *",
                "put the * disk in rod *",
                "move the * disk to rod *",
                "move * disk to rod *",
            ]
            .iter()
            .find_map(|p| s.matches(p)) else {
                return Err(src.error(
                    s.span,
                    format!(
                        "expected a step such as `put red disk in rod 2.`, found `{}`",
                        s.text()
                    ),
                ));
            };
            let d = self.disk(src, &c[0])?;
            let r = c[1].number(src, "rod")?;
            if !self.rods.contains(&r) {
                return Err(src.error(c[1].span, format!("there is no rod {r}")));
            }
            if on.contains(&Support::Disk(d)) {
                return Err(src.error(
                    c[0].span,
                    format!("the {} disk is not clear", self.disks[d]),
                ));
            }
            match self.top_of(&on, r) {
                Some(t) if t == d => out.push(MappedStep {
                    action: None,
                    note: Some(format!(
                        "the {} disk already is the top of rod {r}",
                        self.disks[d]
                    )),
                }),
                top => {
                    let to = top.map_or(Support::Rod(r), Support::Disk);
                    out.push(MappedStep {
                        action: Some(format!(
                            "(move {} {} {})",
                            disk_name(&self.disks[d]),
                            self.support_name(on[d]),
                            self.support_name(to)
                        )),
                        note: None,
                    });
                    on[d] = to;
                }
            }
        }
        Ok(out)
    }
}

impl Scene {
    fn disk(&self, src: &SourceFile, p: &Phrase) -> Result<usize, Diagnostic> {
        let c = p.text();
        self.disks
            .iter()
            .position(|d| *d == c)
            .ok_or_else(|| src.error(p.span, format!("there is no {c} disk")))
    }
}

fn one_sentence(src: &SourceFile, span: Span, what: &str) -> Result<Phrase, Diagnostic> {
    let mut parts = split(src, span, &['.']);
    if parts.len() != 1 {
        return Err(src.error(span, format!("expected {what}")));
    }
    Ok(parts.remove(0))
}

/// Parses a Hanoi task in SayCanPay's phrasing.
///
/// ```
/// use plahx_core::pddl::{SourceFile, Span};
/// use plahx_domains::hanoi::{parse, Support};
/// let text = "move the red disk in rod 2.\nred disk on top of brown disk. brown disk in rod 1. \
///             The disks can be moved in rod 1, rod 2, rod 3. ";
/// let src = SourceFile::new("task.txt", text);
/// let cut = text.find('\n').unwrap();
/// let s = parse(&src, Span::new(0, cut), Span::new(cut + 1, text.len())).unwrap();
/// assert_eq!(s.disks, ["red", "brown"]);
/// assert_eq!(s.on, [Support::Disk(1), Support::Rod(1)]);
/// assert_eq!(s.rods, [1, 2, 3]);
/// assert_eq!(s.goal, (0, 2));
/// ```
pub fn parse(src: &SourceFile, goal: Span, init: Span) -> Result<Scene, Diagnostic> {
    type Placed = Vec<Option<(Support, Span)>>;
    fn disk_of(p: &Phrase, disks: &mut Vec<String>, on: &mut Placed) -> usize {
        let c = p.text();
        match disks.iter().position(|d| *d == c) {
            Some(i) => i,
            None => {
                disks.push(c);
                on.push(None);
                disks.len() - 1
            }
        }
    }
    fn set_on(
        src: &SourceFile,
        on: &mut Placed,
        d: usize,
        s: Support,
        span: Span,
        name: &str,
    ) -> Result<(), Diagnostic> {
        if on[d].is_some() {
            return Err(src.error(span, format!("the {name} disk is given two places")));
        }
        on[d] = Some((s, span));
        Ok(())
    }
    let mut disks: Vec<String> = Vec::new();
    let mut on: Placed = Vec::new();
    let mut rods: Vec<u32> = Vec::new();
    for s in split(src, init, &['.']) {
        if let Some(c) = s
            .matches("* disk on top of * disk")
            .or_else(|| s.matches("* disk is on top of * disk"))
            .or_else(|| s.matches("the * disk is on top of the * disk"))
        {
            let a = disk_of(&c[0].without_article(), &mut disks, &mut on);
            let b = disk_of(&c[1].without_article(), &mut disks, &mut on);
            if a == b {
                return Err(src.error(s.span, "a disk cannot be on top of itself"));
            }
            let name = disks[a].clone();
            set_on(src, &mut on, a, Support::Disk(b), s.span, &name)?;
        } else if let Some(c) = [
            "* disk in rod *",
            "* disk is in rod *",
            "* disk on rod *",
            "* disk is on rod *",
        ]
        .iter()
        .find_map(|p| s.matches(p))
        {
            let a = disk_of(&c[0].without_article(), &mut disks, &mut on);
            let r = c[1].number(src, "rod")?;
            if !rods.contains(&r) {
                rods.push(r);
            }
            let name = disks[a].clone();
            set_on(src, &mut on, a, Support::Rod(r), s.span, &name)?;
        } else if let Some(c) = s
            .matches("the disks can be moved in *")
            .or_else(|| s.matches("disks can be moved in *"))
        {
            for item in c[0].split_at_words(&[",", "and"]) {
                let Some(n) = item.matches("rod *") else {
                    return Err(src.error(
                        item.span,
                        format!("expected `rod N`, found `{}`", item.text()),
                    ));
                };
                let r = n[0].number(src, "rod")?;
                if !rods.contains(&r) {
                    rods.push(r);
                }
            }
        } else {
            return Err(src.error(s.span, format!("unrecognised sentence `{}`", s.text())));
        }
    }
    let g = one_sentence(src, goal, "a goal such as `move the red disk in rod 2.`")?;
    let Some(c) = [
        "move the * disk in rod *",
        "move the * disk to rod *",
        "move the * disk onto rod *",
        "put the * disk in rod *",
        "move * disk in rod *",
    ]
    .iter()
    .find_map(|p| g.matches(p)) else {
        return Err(src.error(
            g.span,
            "expected a goal such as `move the red disk in rod 2.`",
        ));
    };
    let gd = c[0].text();
    let Some(gd) = disks.iter().position(|d| *d == gd) else {
        return Err(src.error(c[0].span, format!("the observation has no {gd} disk")));
    };
    let gr = c[1].number(src, "rod")?;
    if !rods.contains(&gr) {
        rods.push(gr);
    }
    rods.sort_unstable();
    let mut placed = Vec::new();
    for (d, o) in on.iter().enumerate() {
        match o {
            Some((s, _)) => placed.push(*s),
            None => {
                return Err(src.error(
                    init,
                    format!(
                        "the observation does not say where the {} disk is",
                        disks[d]
                    ),
                ))
            }
        }
    }
    // Every disk must stand, through a chain of disks, on a rod; no place holds two disks.
    for d in 0..disks.len() {
        let mut cur = placed[d];
        let mut steps = 0;
        while let Support::Disk(x) = cur {
            steps += 1;
            if steps > disks.len() {
                return Err(src.error(
                    on[d].expect("placed").1,
                    format!("the {} disk is in a cycle of disks", disks[d]),
                ));
            }
            cur = placed[x];
        }
        if let Some(e) = (0..d).find(|&e| placed[e] == placed[d]) {
            return Err(src.error(
                on[d].expect("placed").1,
                format!(
                    "the {} and {} disks rest on the same place",
                    disks[e], disks[d]
                ),
            ));
        }
    }
    Ok(Scene {
        disks,
        on: placed,
        rods,
        goal: (gd, gr),
    })
}

/// Parameters of the Hanoi sampler.
#[derive(Clone, Debug)]
pub struct SampleConfig {
    /// Number of disks, inclusive range.
    pub disks: (usize, usize),
    /// Number of rods, inclusive range.
    pub rods: (u32, u32),
}

impl Default for SampleConfig {
    /// 4–6 disks on 3–4 rods: |S| = (d + r)(2d + 1) is 63–130, the paper's 65–132. (The
    /// SayCanPay episodes have 2–3 disks on 3 rods, |S| 25–42 by this count; the paper's |S|
    /// needs taller towers, and its plan lengths 1–3 then mean a goal disk near the top.)
    fn default() -> Self {
        SampleConfig {
            disks: (4, 6),
            rods: (3, 4),
        }
    }
}

/// Samples a task: one tower of distinctly coloured disks, mostly on rod 1 as in the episodes,
/// and a goal disk among the top three for another rod.
pub fn sample(rng: &mut ChaCha8Rng, cfg: &SampleConfig) -> Scene {
    let n = rng.gen_range(cfg.disks.0..=cfg.disks.1);
    let r = rng.gen_range(cfg.rods.0..=cfg.rods.1);
    let disks: Vec<String> = crate::text::colours::RAVENS
        .choose_multiple(rng, n)
        .map(|c| c.to_string())
        .collect();
    let rods: Vec<u32> = (1..=r).collect();
    let start = if rng.gen_bool(0.8) {
        1
    } else {
        rng.gen_range(1..=r)
    };
    // disks[0] is the top; disks[n - 1] stands on the rod.
    let on: Vec<Support> = (0..n)
        .map(|i| {
            if i + 1 == n {
                Support::Rod(start)
            } else {
                Support::Disk(i + 1)
            }
        })
        .collect();
    let g = rng.gen_range(0..n.min(3));
    let targets: Vec<u32> = rods.iter().copied().filter(|&x| x != start).collect();
    let to = *targets.choose(rng).expect("at least two rods");
    Scene {
        disks,
        on,
        rods,
        goal: (g, to),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(text: &str) -> Result<Scene, Diagnostic> {
        let src = SourceFile::new("t", text);
        let cut = text.find('\n').unwrap();
        parse(&src, Span::new(0, cut), Span::new(cut + 1, text.len()))
    }

    #[test]
    fn retries_map_to_no_action() {
        let text = "move the gray disk in rod 2.\nbrown disk on top of gray disk. gray disk on top of red disk. red disk in rod 1. The disks can be moved in rod 1, rod 2, rod 3.";
        let s = scene(text).unwrap();
        let steps = "put brown disk in rod 3.\nput brown disk in rod 3.\nput gray disk in rod 2.";
        let src = SourceFile::new("steps", steps);
        let spans: Vec<Span> = {
            let mut v = Vec::new();
            let mut at = 0;
            for l in steps.split('\n') {
                v.push(Span::new(at, at + l.len()));
                at += l.len() + 1;
            }
            v
        };
        let m = s.translate(&src, &spans).unwrap();
        assert_eq!(
            m[0].action.as_deref(),
            Some("(move brown-disk gray-disk rod3)")
        );
        assert_eq!(m[1].action, None);
        assert_eq!(
            m[2].action.as_deref(),
            Some("(move gray-disk red-disk rod2)")
        );
    }

    #[test]
    fn errors_point_at_the_sentence() {
        let e = scene("move the red disk in rod 2.\nred disk under blue disk.").unwrap_err();
        assert_eq!(e.position(), "t:2:1");
        let e = scene("move the pink disk in rod 2.\nred disk in rod 1.").unwrap_err();
        assert!(e.message.contains("no pink disk"), "{e}");
        let e = scene("move the red disk in rod 2.\nred disk on top of blue disk. blue disk on top of red disk.").unwrap_err();
        assert!(e.message.contains("cycle"), "{e}");
    }
}
