//! Grippers: BabyAI pickup as SayCanPay phrases it: rooms, an agent, coloured keys, balls and
//! boxes, locked doors.
//!
//! The episodes read "pick up the box." / "Room 1 has blue ball, agent, grey key. Room 2 has
//! green box. The door connecting Room 1 and Room 2 is locked. The blue ball is blocking the
//! door." and step "pick up blue ball", "drop ball in void", "pick up grey key", "toggle grey
//! door", "drop key in void", "pick up green box", "done picking up". What they imply, and the
//! domain (`pddl/grippers.pddl`) models:
//!
//! - the agent never walks in a step: it reaches every room joined to its own by unlocked
//!   doors, and unlocking a door makes the room behind it reachable;
//! - it carries one item at a time, so it drops the key before it picks up the next item;
//!   "drop key in void" leaves the key in the agent's room, and episodes pick a dropped key up
//!   again (seed 7 of the training split);
//! - an item "blocking the door" stands in front of the locked door of its room and must be
//!   picked up before the door can be toggled;
//! - no sentence names a door's colour: a door opens with the key of its colour, so each locked
//!   door's colour is the colour of the key that opens it. [`infer_door_colours`] finds it as
//!   the one assignment of distinct keys to locked doors under which the agent can unlock the
//!   most doors (in three-room episodes the key in the agent's room opens the door to the room
//!   holding the second key, which opens the door to the goal);
//! - "pick up the purple box" names one item, and "the" with several matching items is refused
//!   as ambiguous; "pick up a box" accepts any matching item ([`Goal::AnyOf`] when there are
//!   several), as BabyAI means it: BabyAI writes "a" exactly when several objects match, and
//!   its verifier accepts any of them. STRIPS has no disjunctive goal, so Z marks the accepted
//!   items `(wanted ?o)` and asks for `(picked-wanted)`, which the goal action
//!   `done-picking-up` adds while the agent holds one; the oracle's closing "done picking up"
//!   step is that action.

use crate::text::{capitalize, natural_cmp, pddl_name, sort_literals, split, Phrase};
use crate::{MappedStep, Scene as SceneTrait, TaskText};
use plahx_core::abstraction::{Abstraction, Literal, TypedObject};
use plahx_core::pddl::{Diagnostic, SourceFile, Span};
use rand::seq::SliceRandom;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeSet;

/// The kinds of BabyAI objects the agent can carry.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Kind {
    /// Opens the locked doors of its colour.
    Key,
    /// A ball (the episodes' blockers are balls).
    Ball,
    /// A box.
    Box,
}

impl Kind {
    /// The word (and PDDL type) of the kind.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Key => "key",
            Kind::Ball => "ball",
            Kind::Box => "box",
        }
    }

    fn parse(w: &str) -> Option<Kind> {
        match w {
            "key" => Some(Kind::Key),
            "ball" => Some(Kind::Ball),
            "box" => Some(Kind::Box),
            _ => None,
        }
    }
}

/// An item in a room.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Item {
    /// The colour word(s), lower-cased.
    pub colour: String,
    /// Key, ball or box.
    pub kind: Kind,
    /// The room it is in.
    pub room: u32,
    /// The door (index into [`Scene::doors`]) the item stands in front of.
    pub blocking: Option<usize>,
}

/// A door between two rooms.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Door {
    /// The rooms, the smaller number first.
    pub rooms: (u32, u32),
    /// The colour: stated, or inferred from the keys; `None` when no key opens it.
    pub colour: Option<String>,
}

/// What the goal asks the agent to pick up.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Goal {
    /// This item ("pick up the purple box", or "a box" when only one box exists).
    Item(usize),
    /// Any of these items, at least two, in the order of [`Scene::items`] ("pick up a box"
    /// with several boxes).
    AnyOf(Vec<usize>),
}

/// A Grippers task. Every door is locked (the only kind of door the episodes describe).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Scene {
    /// Room numbers, ascending.
    pub rooms: Vec<u32>,
    /// The agent's room.
    pub agent: u32,
    /// Items in the order the observation lists them.
    pub items: Vec<Item>,
    /// The locked doors.
    pub doors: Vec<Door>,
    /// What to pick up.
    pub goal: Goal,
}

/// The PDDL object of room `n`.
pub fn room_name(n: u32) -> String {
    format!("room{n}")
}

fn door_name(d: &Door) -> String {
    format!("door-{}-{}", d.rooms.0, d.rooms.1)
}

impl Scene {
    /// PDDL names of the items: `colour-kind`, with `-2`, `-3` … for repeats, numbered by room so
    /// that the names do not depend on the order of the sentences.
    pub fn item_names(&self) -> Vec<String> {
        let mut order: Vec<usize> = (0..self.items.len()).collect();
        order.sort_by_key(|&i| (self.items[i].room, self.items[i].blocking.is_some(), i));
        let mut names = vec![String::new(); self.items.len()];
        let mut seen: Vec<String> = Vec::new();
        for i in order {
            let it = &self.items[i];
            let base = format!("{}-{}", pddl_name(&it.colour), it.kind.name());
            let k = seen.iter().filter(|s| **s == base).count();
            names[i] = if k == 0 {
                base.clone()
            } else {
                format!("{base}-{}", k + 1)
            };
            seen.push(base);
        }
        names
    }

    /// Whether the description of item `i` needs its colour to single it out.
    fn needs_colour(&self, i: usize) -> bool {
        let g = &self.items[i];
        self.items.iter().filter(|j| j.kind == g.kind).count() > 1
    }

    /// Whether no other item has item `i`'s colour and kind.
    fn is_unique(&self, i: usize) -> bool {
        let g = &self.items[i];
        self.items
            .iter()
            .filter(|j| j.kind == g.kind && j.colour == g.colour)
            .count()
            == 1
    }

    /// The items the goal accepts.
    pub fn wanted(&self) -> Vec<usize> {
        match &self.goal {
            Goal::Item(i) => vec![*i],
            Goal::AnyOf(v) => v.clone(),
        }
    }
}

/// Which doors the agent can unlock when door `d` has colour `colours[d]`: it repeatedly opens
/// a door next to the rooms it reaches with a key lying (or blocking) in one of them.
fn unlockable(scene: &Scene, colours: &[Option<&str>]) -> usize {
    let mut region: BTreeSet<u32> = BTreeSet::from([scene.agent]);
    let mut open = vec![false; scene.doors.len()];
    loop {
        let mut changed = false;
        for (d, door) in scene.doors.iter().enumerate() {
            if open[d] {
                continue;
            }
            let (a, b) = door.rooms;
            if !(region.contains(&a) || region.contains(&b)) {
                continue;
            }
            let Some(c) = colours[d] else { continue };
            let has_key = scene
                .items
                .iter()
                .any(|i| i.kind == Kind::Key && i.colour == c && region.contains(&i.room));
            if has_key {
                open[d] = true;
                region.insert(a);
                region.insert(b);
                changed = true;
            }
        }
        if !changed {
            return open.iter().filter(|o| **o).count();
        }
    }
}

/// Gives each door without a stated colour the colour of the key that opens it: of all
/// assignments of distinct keys (or none; a key of a door whose colour is stated is taken) to
/// those doors, the one under which the agent can
/// unlock the most doors. Two different colourings that tie are an error: the text does not
/// say which door is which.
pub fn infer_door_colours(scene: &mut Scene) -> Result<(), String> {
    let free: Vec<usize> = (0..scene.doors.len())
        .filter(|&d| scene.doors[d].colour.is_none())
        .collect();
    // Each stated door colour takes one key of that colour out of the pool.
    let mut keys: Vec<usize> = (0..scene.items.len())
        .filter(|&i| scene.items[i].kind == Kind::Key)
        .collect();
    for d in &scene.doors {
        if let Some(c) = &d.colour {
            if let Some(p) = keys.iter().position(|&k| scene.items[k].colour == *c) {
                keys.remove(p);
            }
        }
    }
    if free.is_empty() || keys.is_empty() {
        return Ok(());
    }
    if free.len() > 6 || keys.len() > 8 {
        return Err(format!(
            "too many locked doors ({}) or keys ({}) to infer the door colours",
            free.len(),
            keys.len()
        ));
    }
    let mut best: Option<(usize, Vec<Option<String>>)> = None;
    let mut tie = false;
    let mut choice: Vec<Option<usize>> = vec![None; free.len()];
    let mut used = vec![false; keys.len()];
    #[allow(clippy::too_many_arguments)]
    fn search(
        scene: &Scene,
        free: &[usize],
        keys: &[usize],
        at: usize,
        choice: &mut Vec<Option<usize>>,
        used: &mut Vec<bool>,
        best: &mut Option<(usize, Vec<Option<String>>)>,
        tie: &mut bool,
    ) {
        if at == free.len() {
            let mut colours: Vec<Option<&str>> =
                scene.doors.iter().map(|d| d.colour.as_deref()).collect();
            for (j, &d) in free.iter().enumerate() {
                colours[d] = choice[j].map(|k| scene.items[keys[k]].colour.as_str());
            }
            let score = unlockable(scene, &colours);
            let colouring: Vec<Option<String>> = free
                .iter()
                .map(|&d| colours[d].map(str::to_string))
                .collect();
            match best {
                Some((s, c)) if score < *s || (score == *s && *c == colouring) => {}
                Some((s, _)) if score == *s => *tie = true,
                _ => {
                    *best = Some((score, colouring));
                    *tie = false;
                }
            }
            return;
        }
        choice[at] = None;
        search(scene, free, keys, at + 1, choice, used, best, tie);
        for k in 0..keys.len() {
            if !used[k] {
                used[k] = true;
                choice[at] = Some(k);
                search(scene, free, keys, at + 1, choice, used, best, tie);
                used[k] = false;
            }
        }
        choice[at] = None;
    }
    search(
        scene,
        &free,
        &keys,
        0,
        &mut choice,
        &mut used,
        &mut best,
        &mut tie,
    );
    let (score, colouring) = best.expect("at least one assignment");
    if tie && score > 0 {
        return Err("the keys do not determine the door colours: several assignments of keys to locked doors open as many doors".into());
    }
    for (j, &d) in free.iter().enumerate() {
        scene.doors[d].colour = colouring[j].clone();
    }
    Ok(())
}

impl SceneTrait for Scene {
    fn abstraction(&self) -> Abstraction {
        let names = self.item_names();
        let mut z = Abstraction::default();
        for &r in &self.rooms {
            z.objects.push(TypedObject {
                name: room_name(r),
                ty: "room".into(),
            });
        }
        let mut doors: Vec<&Door> = self.doors.iter().collect();
        doors.sort_by_key(|d| d.rooms);
        for d in &doors {
            z.objects.push(TypedObject {
                name: door_name(d),
                ty: "door".into(),
            });
        }
        let mut colours: Vec<String> = self
            .items
            .iter()
            .filter(|i| i.kind == Kind::Key)
            .map(|i| pddl_name(&i.colour))
            .chain(
                self.doors
                    .iter()
                    .filter_map(|d| d.colour.as_deref().map(pddl_name)),
            )
            .collect();
        colours.sort();
        colours.dedup();
        for c in colours {
            z.objects.push(TypedObject {
                name: c,
                ty: "colour".into(),
            });
        }
        for kind in [Kind::Key, Kind::Ball, Kind::Box] {
            let mut v: Vec<&String> = (0..self.items.len())
                .filter(|&i| self.items[i].kind == kind)
                .map(|i| &names[i])
                .collect();
            v.sort_by(|a, b| natural_cmp(a, b));
            for n in v {
                z.objects.push(TypedObject {
                    name: n.clone(),
                    ty: kind.name().into(),
                });
            }
        }
        let mut init = vec![
            Literal::atom("reachable", &[&room_name(self.agent)]),
            Literal::atom("handempty", &[]),
        ];
        for (i, it) in self.items.iter().enumerate() {
            match it.blocking {
                None => init.push(Literal::atom("at", &[&names[i], &room_name(it.room)])),
                Some(d) => init.push(Literal::atom(
                    "blocking",
                    &[&names[i], &door_name(&self.doors[d]), &room_name(it.room)],
                )),
            }
            if it.kind == Kind::Key {
                init.push(Literal::atom(
                    "key-colour",
                    &[&names[i], &pddl_name(&it.colour)],
                ));
            }
        }
        for (d, door) in self.doors.iter().enumerate() {
            let n = door_name(door);
            if !self.items.iter().any(|i| i.blocking == Some(d)) {
                init.push(Literal::atom("unblocked", &[&n]));
            }
            init.push(Literal::atom("locked", &[&n]));
            let (a, b) = (room_name(door.rooms.0), room_name(door.rooms.1));
            init.push(Literal::atom("connects", &[&n, &a, &b]));
            init.push(Literal::atom("connects", &[&n, &b, &a]));
            if let Some(c) = &door.colour {
                init.push(Literal::atom("door-colour", &[&n, &pddl_name(c)]));
            }
        }
        if let Goal::AnyOf(v) = &self.goal {
            for &i in v {
                init.push(Literal::atom("wanted", &[&names[i]]));
            }
        }
        sort_literals(
            &mut init,
            &[
                "reachable",
                "at",
                "blocking",
                "unblocked",
                "holding",
                "handempty",
                "locked",
                "connects",
                "key-colour",
                "door-colour",
                "wanted",
            ],
        );
        z.init = init;
        z.goal = match &self.goal {
            Goal::Item(i) => vec![Literal::atom("holding", &[&names[*i]])],
            Goal::AnyOf(_) => vec![Literal::atom("picked-wanted", &[])],
        };
        z
    }

    fn render(&self, rng: &mut ChaCha8Rng) -> TaskText {
        let upper = rng.gen_bool(0.3);
        let goal = match &self.goal {
            Goal::Item(i) => {
                let g = &self.items[*i];
                if self.needs_colour(*i) || rng.gen_bool(0.4) {
                    format!("pick up the {} {}.", g.colour, g.kind.name())
                } else {
                    format!("pick up the {}.", g.kind.name())
                }
            }
            Goal::AnyOf(v) => {
                // The colour goes in when the accepted items are not all items of their kind.
                let g = &self.items[v[0]];
                let of_kind = self.items.iter().filter(|i| i.kind == g.kind).count();
                if v.len() < of_kind {
                    format!("pick up a {} {}.", g.colour, g.kind.name())
                } else {
                    format!("pick up a {}.", g.kind.name())
                }
            }
        };
        let goal = if upper { capitalize(&goal) } else { goal };
        let mut sentences = Vec::new();
        for &r in &self.rooms {
            let mut things: Vec<String> = self
                .items
                .iter()
                .filter(|i| i.room == r)
                .map(|i| format!("{} {}", i.colour, i.kind.name()))
                .collect();
            things.shuffle(rng);
            if r == self.agent {
                let at = rng.gen_range(0..=things.len());
                things.insert(at, "agent".into());
            }
            if !things.is_empty() {
                sentences.push(format!("Room {r} has {}.", things.join(", ")));
            }
        }
        let mut doors: Vec<&Door> = self.doors.iter().collect();
        doors.sort_by_key(|d| d.rooms);
        for d in doors {
            sentences.push(format!(
                "The door connecting Room {} and Room {} is locked.",
                d.rooms.0, d.rooms.1
            ));
        }
        for i in &self.items {
            if i.blocking.is_some() {
                sentences.push(format!(
                    "The {} {} is blocking the door.",
                    i.colour,
                    i.kind.name()
                ));
            }
        }
        TaskText {
            goal,
            init: sentences.join(" "),
        }
    }

    fn done_is_an_action(&self) -> bool {
        matches!(self.goal, Goal::AnyOf(_))
    }

    fn translate(&self, src: &SourceFile, steps: &[Span]) -> Result<Vec<MappedStep>, Diagnostic> {
        let names = self.item_names();
        #[derive(Clone, Copy, PartialEq)]
        enum Where {
            At(u32),
            Blocking(usize, u32),
            Held,
        }
        let mut place: Vec<Where> = self
            .items
            .iter()
            .map(|i| match i.blocking {
                Some(d) => Where::Blocking(d, i.room),
                None => Where::At(i.room),
            })
            .collect();
        let mut reachable: BTreeSet<u32> = BTreeSet::from([self.agent]);
        let mut locked = vec![true; self.doors.len()];
        let mut agent = self.agent;
        let mut held: Option<usize> = None;
        let mut out = Vec::new();
        for &span in steps {
            let parts = split(src, span, &['.']);
            let [s] = parts.as_slice() else {
                return Err(src.error(span, "expected one step such as `pick up blue key`"));
            };
            let action = if let Some(c) = s
                .matches("pick up the *")
                .or_else(|| s.matches("pick up *"))
            {
                let (colour, kind) = colour_kind(src, &c[0])?;
                let candidates: Vec<usize> = (0..self.items.len())
                    .filter(|&i| {
                        self.items[i].kind == kind
                            && colour.as_ref().is_none_or(|c| *c == self.items[i].colour)
                    })
                    .filter(|&i| place[i] != Where::Held)
                    .collect();
                let reach = |i: &usize| match place[*i] {
                    Where::At(r) | Where::Blocking(_, r) => reachable.contains(&r),
                    Where::Held => false,
                };
                let Some(&i) = candidates.iter().find(|i| reach(i)).or(candidates.first()) else {
                    return Err(
                        src.error(c[0].span, format!("there is no {} to pick up", c[0].text()))
                    );
                };
                let a = match place[i] {
                    Where::At(r) => {
                        agent = r;
                        format!("(pick-up {} {})", names[i], room_name(r))
                    }
                    Where::Blocking(d, r) => {
                        agent = r;
                        format!(
                            "(pick-up-blocker {} {} {})",
                            names[i],
                            door_name(&self.doors[d]),
                            room_name(r)
                        )
                    }
                    Where::Held => unreachable!("held items are not candidates"),
                };
                place[i] = Where::Held;
                held = Some(i);
                a
            } else if let Some(c) = s
                .matches("toggle the * door")
                .or_else(|| s.matches("toggle * door"))
            {
                let colour = c[0].text();
                let Some(k) = held.filter(|&k| self.items[k].kind == Kind::Key) else {
                    return Err(src.error(s.span, "the agent toggles a door without holding a key"));
                };
                let adjacent = |d: usize| {
                    let (a, b) = self.doors[d].rooms;
                    reachable.contains(&a) || reachable.contains(&b)
                };
                let of_colour: Vec<usize> = (0..self.doors.len())
                    .filter(|&d| self.doors[d].colour.as_deref() == Some(colour.as_str()))
                    .collect();
                let Some(&d) = of_colour
                    .iter()
                    .find(|&&d| locked[d] && adjacent(d))
                    .or(of_colour.iter().find(|&&d| adjacent(d)))
                    .or(of_colour.first())
                else {
                    return Err(src.error(
                        c[0].span,
                        format!("no door is {colour}: no key of that colour opens a locked door"),
                    ));
                };
                let (a, b) = self.doors[d].rooms;
                let (from, to) = if reachable.contains(&a) {
                    (a, b)
                } else {
                    (b, a)
                };
                locked[d] = false;
                reachable.insert(to);
                agent = from;
                format!(
                    "(toggle {} {} {} {} {})",
                    door_name(&self.doors[d]),
                    names[k],
                    pddl_name(&colour),
                    room_name(from),
                    room_name(to)
                )
            } else if let Some(c) = s
                .matches("drop * in void")
                .or_else(|| s.matches("drop the * in void"))
            {
                let kind = c[0].text();
                let Some(i) = held else {
                    return Err(
                        src.error(s.span, "the agent drops something while holding nothing")
                    );
                };
                if self.items[i].kind.name() != kind
                    && format!("{} {}", self.items[i].colour, self.items[i].kind.name()) != kind
                {
                    return Err(src.error(
                        c[0].span,
                        format!(
                            "the agent holds the {} {}, not a {kind}",
                            self.items[i].colour,
                            self.items[i].kind.name()
                        ),
                    ));
                }
                place[i] = Where::At(agent);
                held = None;
                format!("(drop {} {})", names[i], room_name(agent))
            } else if s.matches("done picking up").is_some() {
                let Goal::AnyOf(wanted) = &self.goal else {
                    return Err(src.error(
                        s.span,
                        "`done picking up` is an action only when the goal accepts any of several items",
                    ));
                };
                let Some(i) = held else {
                    return Err(src.error(s.span, "the agent is done while holding nothing"));
                };
                if !wanted.contains(&i) {
                    return Err(src.error(
                        s.span,
                        format!(
                            "the agent is done holding the {} {}, which the goal does not ask for",
                            self.items[i].colour,
                            self.items[i].kind.name()
                        ),
                    ));
                }
                format!("(done-picking-up {})", names[i])
            } else {
                return Err(src.error(s.span, format!("unrecognised step `{}`", s.text())));
            };
            out.push(MappedStep {
                action: Some(action),
                note: None,
            });
        }
        Ok(out)
    }
}

/// `[colour] kind`: the kind is the last word.
fn colour_kind(src: &SourceFile, p: &Phrase) -> Result<(Option<String>, Kind), Diagnostic> {
    let p = p.without_article();
    let Some(last) = p.words.last() else {
        return Err(src.error(p.span, "expected an object such as `blue key`"));
    };
    let Some(kind) = Kind::parse(&last.text) else {
        return Err(src.error(
            last.span,
            format!(
                "unknown kind of object `{}` (expected key, ball or box)",
                last.text
            ),
        ));
    };
    let colour = (p.len() > 1).then(|| p.slice(0, p.len() - 1).text());
    Ok((colour, kind))
}

/// Parses a Grippers task in SayCanPay's phrasing and infers the door colours.
///
/// ```
/// use plahx_core::pddl::{SourceFile, Span};
/// let text = "pick up the ball.\nRoom 1 has green ball. Room 2 has agent, yellow key. \
///   Room 3 has red key. The door connecting Room 1 and Room 2 is locked. \
///   The door connecting Room 2 and Room 3 is locked. ";
/// let src = SourceFile::new("task.txt", text);
/// let cut = text.find('\n').unwrap();
/// let s = plahx_domains::grippers::parse(&src, Span::new(0, cut), Span::new(cut + 1, text.len())).unwrap();
/// assert_eq!(s.doors[0].colour.as_deref(), Some("red"));    // room 1 – room 2
/// assert_eq!(s.doors[1].colour.as_deref(), Some("yellow")); // room 2 – room 3
/// ```
pub fn parse(src: &SourceFile, goal: Span, init: Span) -> Result<Scene, Diagnostic> {
    let mut rooms: BTreeSet<u32> = BTreeSet::new();
    let mut agent: Option<(u32, Span)> = None;
    let mut items: Vec<Item> = Vec::new();
    let mut doors: Vec<Door> = Vec::new();
    /// A "blocking the door" sentence: the item, the door's rooms or the room it leads to if
    /// named, and the sentence.
    type Blocker = (Phrase, Option<(u32, u32)>, Option<u32>, Span);
    let mut blockers: Vec<Blocker> = Vec::new();
    for s in split(src, init, &['.']) {
        if let Some(c) = s.matches("room * has *") {
            let r = c[0].number(src, "room")?;
            rooms.insert(r);
            for thing in c[1].split_at_words(&[",", "and"]) {
                if thing.text() == "agent" || thing.text() == "the agent" {
                    if let Some((_, at)) = agent {
                        let (l, col) = src.line_col(at.start as usize);
                        return Err(src.error(
                            thing.span,
                            format!("a second agent (the first is at {l}:{col})"),
                        ));
                    }
                    agent = Some((r, thing.span));
                    continue;
                }
                let (colour, kind) = colour_kind(src, &thing)?;
                let Some(colour) = colour else {
                    return Err(src.error(thing.span, format!("the {} has no colour", kind.name())));
                };
                items.push(Item {
                    colour,
                    kind,
                    room: r,
                    blocking: None,
                });
            }
        } else if let Some(c) = [
            "the door connecting room * and room * is locked",
            "the door between room * and room * is locked",
            "the * door connecting room * and room * is locked",
            "the * door between room * and room * is locked",
        ]
        .iter()
        .find_map(|p| s.matches(p))
        {
            let (colour, a, b) = if c.len() == 3 {
                (Some(c[0].text()), &c[1], &c[2])
            } else {
                (None, &c[0], &c[1])
            };
            let (a, b) = (a.number(src, "room")?, b.number(src, "room")?);
            if a == b {
                return Err(src.error(s.span, "a door connects two different rooms"));
            }
            let key = (a.min(b), a.max(b));
            if doors.iter().any(|d| d.rooms == key) {
                return Err(src.error(
                    s.span,
                    format!("the door between Room {a} and Room {b} is described twice"),
                ));
            }
            rooms.insert(a);
            rooms.insert(b);
            doors.push(Door { rooms: key, colour });
        } else if let Some(c) = [
            "the door connecting room * and room * is *",
            "the door between room * and room * is *",
        ]
        .iter()
        .find_map(|p| s.matches(p))
        {
            return Err(src.error(
                c[2].span,
                format!("a door that is `{}` is not supported: the domain models locked doors only (every door in the peer data is locked)", c[2].text()),
            ));
        } else if let Some(c) = s.matches("the * is blocking the door") {
            blockers.push((c[0].clone(), None, None, s.span));
        } else if let Some(c) = s.matches("the * is blocking the door connecting room * and room *")
        {
            let (a, b) = (c[1].number(src, "room")?, c[2].number(src, "room")?);
            blockers.push((c[0].clone(), Some((a.min(b), a.max(b))), None, s.span));
        } else if let Some(c) = s.matches("the * is blocking the door to room *") {
            let to = c[1].number(src, "room")?;
            blockers.push((c[0].clone(), None, Some(to), s.span));
        } else {
            return Err(src.error(s.span, format!("unrecognised sentence `{}`", s.text())));
        }
    }
    let Some((agent, _)) = agent else {
        return Err(src.error(
            init,
            "the observation does not say which room has the agent",
        ));
    };
    for (what, between, to, span) in blockers {
        let (colour, kind) = colour_kind(src, &what)?;
        let matching: Vec<usize> = (0..items.len())
            .filter(|&i| {
                items[i].kind == kind
                    && colour.as_ref().is_none_or(|c| *c == items[i].colour)
                    && items[i].blocking.is_none()
            })
            .collect();
        let i = match matching.as_slice() {
            [i] => *i,
            [] => return Err(src.error(what.span, format!("no room has the {}", what.text()))),
            _ => {
                return Err(src.error(
                    what.span,
                    format!(
                        "several items are `{}`: the text does not say which blocks the door",
                        what.text()
                    ),
                ))
            }
        };
        let room = items[i].room;
        let near: Vec<usize> = (0..doors.len())
            .filter(|&d| doors[d].rooms.0 == room || doors[d].rooms.1 == room)
            .filter(|&d| between.is_none_or(|b| doors[d].rooms == b))
            .filter(|&d| to.is_none_or(|t| doors[d].rooms.0 == t || doors[d].rooms.1 == t))
            .collect();
        match near.as_slice() {
            [d] => {
                if items.iter().any(|x| x.blocking == Some(*d)) {
                    return Err(src.error(span, "two items block the same door"));
                }
                items[i].blocking = Some(*d)
            }
            [] => {
                return Err(src.error(
                    span,
                    format!(
                        "Room {room}, where the {} is, has no such locked door",
                        what.text()
                    ),
                ))
            }
            _ => {
                return Err(src.error(
                    span,
                    format!(
                        "Room {room} has several locked doors: say which one the {} blocks",
                        what.text()
                    ),
                ))
            }
        }
    }
    let gp = split(src, goal, &['.']);
    let [g] = gp.as_slice() else {
        return Err(src.error(goal, "expected a goal such as `pick up the purple box.`"));
    };
    // "a"/"an" accepts any matching item; "the" (or no article) names one.
    let Some((c, any)) = [
        ("pick up the *", false),
        ("pick up a *", true),
        ("pick up an *", true),
        ("pick up *", false),
    ]
    .iter()
    .find_map(|(p, any)| g.matches(p).map(|c| (c, *any))) else {
        return Err(src.error(g.span, "expected a goal such as `pick up the purple box.`"));
    };
    let (colour, kind) = colour_kind(src, &c[0])?;
    let matching: Vec<usize> = (0..items.len())
        .filter(|&i| items[i].kind == kind && colour.as_ref().is_none_or(|c| *c == items[i].colour))
        .collect();
    let goal = match matching.as_slice() {
        [i] => Goal::Item(*i),
        [] => return Err(src.error(c[0].span, format!("the observation has no {}", c[0].text()))),
        _ if any => Goal::AnyOf(matching),
        _ => {
            return Err(src.error(
                c[0].span,
                format!(
                    "several items match `{0}`: `the {0}` names one; say `a {0}` to accept any of them, or add what tells them apart",
                    c[0].text()
                ),
            ))
        }
    };
    if !rooms.contains(&agent) {
        rooms.insert(agent);
    }
    let mut scene = Scene {
        rooms: rooms.into_iter().collect(),
        agent,
        items,
        doors,
        goal,
    };
    infer_door_colours(&mut scene).map_err(|m| src.error(init, m))?;
    Ok(scene)
}

/// Parameters of the Grippers sampler.
#[derive(Clone, Debug)]
pub struct SampleConfig {
    /// Weights of the episodes' three task shapes: one locked door (4 steps), one locked door
    /// with a ball blocking it (6 steps), two doors to unlock in turn (7 steps). The episodes
    /// have about a third of each.
    pub shapes: [f64; 3],
    /// Probability of a third room (behind a door no key opens) in the one-door shapes.
    pub third_room: f64,
    /// Most distractor balls and boxes. The sampler uses more in two rooms and fewer in three,
    /// which keeps |S| near the paper's range (it grows with items × rooms × doors).
    pub max_distractors: usize,
}

impl Default for SampleConfig {
    fn default() -> Self {
        SampleConfig {
            shapes: [1.0, 1.0, 1.0],
            third_room: 0.25,
            max_distractors: 3,
        }
    }
}

/// Samples a task: rooms in a row behind locked doors; a chain of one or two doors the agent
/// must unlock, each with its key in a room reachable before it; the goal (a ball or box) in the
/// room behind the last; in the blocked shape a ball in front of the first door; distractors.
/// Returns `None` for a draw whose text would not determine the task (the door colours must be
/// what [`infer_door_colours`] reads back, the goal must single out one item): the caller
/// draws again.
pub fn sample(rng: &mut ChaCha8Rng, cfg: &SampleConfig) -> Option<Scene> {
    let total: f64 = cfg.shapes.iter().sum();
    let mut x = rng.gen_range(0.0..total.max(f64::MIN_POSITIVE));
    let mut shape = 0;
    while shape < 2 && x >= cfg.shapes[shape] {
        x -= cfg.shapes[shape];
        shape += 1;
    }
    let (chain_len, blocked) = match shape {
        0 => (1, false),
        1 => (1, true),
        _ => (2, false),
    };
    let n: u32 = if chain_len == 2 || rng.gen_bool(cfg.third_room) {
        3
    } else {
        2
    };
    let rooms: Vec<u32> = (1..=n).collect();
    let mut doors: Vec<Door> = (1..n)
        .map(|r| Door {
            rooms: (r, r + 1),
            colour: None,
        })
        .collect();
    // A blocked door must be the only door of the agent's room: the agent starts at an end.
    let agent = if blocked {
        *[1, n].choose(rng)?
    } else {
        *rooms.choose(rng)?
    };
    let distractors = match (n, chain_len, blocked) {
        (2, _, true) => rng.gen_range(1..=2),
        (2, _, false) => rng.gen_range(1..=3),
        (_, 1, _) => rng.gen_range(0..=2),
        _ => rng.gen_range(0..=1),
    }
    .min(cfg.max_distractors);
    let mut palette: Vec<&str> = crate::text::colours::BABYAI.to_vec();
    palette.shuffle(rng);
    let mut region: BTreeSet<u32> = BTreeSet::from([agent]);
    let mut items: Vec<Item> = Vec::new();
    let mut opened: Vec<usize> = Vec::new();
    let mut behind = agent;
    for colour in palette.iter().take(chain_len) {
        let options: Vec<usize> = (0..doors.len())
            .filter(|d| !opened.contains(d))
            .filter(|&d| region.contains(&doors[d].rooms.0) != region.contains(&doors[d].rooms.1))
            .collect();
        let &d = options.choose(rng)?;
        let key_room = *region.iter().collect::<Vec<_>>().choose(rng)?;
        let colour = colour.to_string();
        items.push(Item {
            colour: colour.clone(),
            kind: Kind::Key,
            room: *key_room,
            blocking: None,
        });
        doors[d].colour = Some(colour);
        let (a, b) = doors[d].rooms;
        behind = if region.contains(&a) { b } else { a };
        region.insert(a);
        region.insert(b);
        opened.push(d);
    }
    let goal_kind = if rng.gen_bool(0.5) {
        Kind::Ball
    } else {
        Kind::Box
    };
    let goal_colour = palette.choose(rng)?.to_string();
    items.push(Item {
        colour: goal_colour,
        kind: goal_kind,
        room: behind,
        blocking: None,
    });
    let goal_item = items.len() - 1;
    // A ball in front of the first door, on the agent's side, when the agent's room has only
    // that door (so that "the door" is unambiguous, as in the episodes).
    let first = opened[0];
    let agent_doors = (0..doors.len())
        .filter(|&d| doors[d].rooms.0 == agent || doors[d].rooms.1 == agent)
        .count();
    let at_agent = doors[first].rooms.0 == agent || doors[first].rooms.1 == agent;
    if blocked {
        if !(at_agent && agent_doors == 1) {
            return None;
        }
        let colour = palette.choose(rng)?.to_string();
        items.push(Item {
            colour,
            kind: Kind::Ball,
            room: agent,
            blocking: Some(first),
        });
    }
    for _ in 0..distractors {
        let kind = if rng.gen_bool(0.5) {
            Kind::Ball
        } else {
            Kind::Box
        };
        let colour = palette.choose(rng)?.to_string();
        let room = *rooms.choose(rng)?;
        items.push(Item {
            colour,
            kind,
            room,
            blocking: None,
        });
    }
    let mut order: Vec<usize> = (0..items.len()).collect();
    order.shuffle(rng);
    let goal = order.iter().position(|&i| i == goal_item)?;
    let items: Vec<Item> = order.iter().map(|&i| items[i].clone()).collect();
    let scene = Scene {
        rooms,
        agent,
        items,
        doors,
        goal: Goal::Item(goal),
    };
    if !scene.is_unique(goal) {
        return None;
    }
    // "The green ball is blocking the door" must single out one item too.
    let unique = |i: &Item| {
        scene
            .items
            .iter()
            .filter(|j| j.kind == i.kind && j.colour == i.colour)
            .count()
            == 1
    };
    if !scene
        .items
        .iter()
        .filter(|i| i.blocking.is_some())
        .all(unique)
    {
        return None;
    }
    // The door colours must be what the text implies.
    let mut blind = scene.clone();
    for d in &mut blind.doors {
        d.colour = None;
    }
    infer_door_colours(&mut blind).ok()?;
    if blind.doors != scene.doors {
        return None;
    }
    Some(scene)
}
