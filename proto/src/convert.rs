//! Conversions between the core's island messages and their wire form.
//!
//! Core → wire is total (`From`); wire → core is checked (`TryFrom`): a message from the
//! network may miss a required field or break an invariant (a conflict pair must be ordered),
//! and is then rejected with a [`WireError`] naming the field, never accepted half-read.

use crate::v1;
use plahx_core::plahx::{
    ConflictEvent, Fitness, GenerationStats, GenerationStep, InputSignal, IslandReport, Mailbox,
    Migrant, OutputSignal,
};
use std::time::Duration;

/// A wire message that does not make a core message.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum WireError {
    #[error("missing field `{0}`")]
    Missing(&'static str),
    #[error("invalid `{field}`: {reason}")]
    Invalid { field: &'static str, reason: String },
}

fn need<T>(v: Option<T>, field: &'static str) -> Result<T, WireError> {
    v.ok_or(WireError::Missing(field))
}

impl From<Fitness> for v1::Fitness {
    fn from(f: Fitness) -> Self {
        v1::Fitness {
            unsolved: f.unsolved,
            score: f.score,
            subspace: f.subspace,
        }
    }
}

impl From<v1::Fitness> for Fitness {
    fn from(f: v1::Fitness) -> Self {
        Fitness {
            unsolved: f.unsolved,
            score: f.score,
            subspace: f.subspace,
        }
    }
}

impl From<Migrant> for v1::Migrant {
    fn from(m: Migrant) -> Self {
        v1::Migrant {
            genome: m.genome,
            fitness: Some(m.fitness.into()),
        }
    }
}

impl TryFrom<v1::Migrant> for Migrant {
    type Error = WireError;
    fn try_from(m: v1::Migrant) -> Result<Self, WireError> {
        Ok(Migrant {
            genome: m.genome,
            fitness: need(m.fitness, "migrant.fitness")?.into(),
        })
    }
}

impl From<ConflictEvent> for v1::ConflictEvent {
    fn from(e: ConflictEvent) -> Self {
        v1::ConflictEvent {
            first: e.first,
            second: e.second,
        }
    }
}

impl TryFrom<v1::ConflictEvent> for ConflictEvent {
    type Error = WireError;
    fn try_from(e: v1::ConflictEvent) -> Result<Self, WireError> {
        if e.first >= e.second {
            return Err(WireError::Invalid {
                field: "conflict_event",
                reason: format!("pair ({}, {}) is not ascending", e.first, e.second),
            });
        }
        Ok(ConflictEvent {
            first: e.first,
            second: e.second,
        })
    }
}

fn migrants_from_wire(ms: Vec<v1::Migrant>) -> Result<Vec<Migrant>, WireError> {
    ms.into_iter().map(Migrant::try_from).collect()
}

fn events_from_wire(es: Vec<v1::ConflictEvent>) -> Result<Vec<ConflictEvent>, WireError> {
    es.into_iter().map(ConflictEvent::try_from).collect()
}

impl From<InputSignal> for v1::InputSignal {
    fn from(s: InputSignal) -> Self {
        use v1::input_signal::Kind;
        let kind = match s {
            InputSignal::Migrants {
                from,
                generation,
                migrants,
            } => Kind::Migrants(v1::MigrantsIn {
                from,
                generation,
                migrants: migrants.into_iter().map(Into::into).collect(),
            }),
            InputSignal::ConflictDeltas {
                from,
                generation,
                events,
            } => Kind::ConflictDeltas(v1::ConflictDeltasIn {
                from,
                generation,
                events: events.into_iter().map(Into::into).collect(),
            }),
            InputSignal::Bound { value } => Kind::Bound(v1::Bound { value }),
            InputSignal::Stop => Kind::Stop(v1::Stop {}),
        };
        v1::InputSignal { kind: Some(kind) }
    }
}

impl TryFrom<v1::InputSignal> for InputSignal {
    type Error = WireError;
    fn try_from(s: v1::InputSignal) -> Result<Self, WireError> {
        use v1::input_signal::Kind;
        Ok(match need(s.kind, "input_signal.kind")? {
            Kind::Migrants(m) => InputSignal::Migrants {
                from: m.from,
                generation: m.generation,
                migrants: migrants_from_wire(m.migrants)?,
            },
            Kind::ConflictDeltas(c) => InputSignal::ConflictDeltas {
                from: c.from,
                generation: c.generation,
                events: events_from_wire(c.events)?,
            },
            Kind::Bound(b) => InputSignal::Bound { value: b.value },
            Kind::Stop(_) => InputSignal::Stop,
        })
    }
}

impl From<OutputSignal> for v1::OutputSignal {
    fn from(s: OutputSignal) -> Self {
        use v1::output_signal::Kind;
        let kind = match s {
            OutputSignal::PlanFound {
                individual,
                generation,
                cost,
                plan,
            } => Kind::PlanFound(v1::PlanFound {
                individual,
                generation,
                cost,
                plan,
            }),
            OutputSignal::Migrants {
                generation,
                migrants,
            } => Kind::Migrants(v1::MigrantsOut {
                generation,
                migrants: migrants.into_iter().map(Into::into).collect(),
            }),
            OutputSignal::ConflictDeltas { generation, events } => {
                Kind::ConflictDeltas(v1::ConflictDeltasOut {
                    generation,
                    events: events.into_iter().map(Into::into).collect(),
                })
            }
        };
        v1::OutputSignal { kind: Some(kind) }
    }
}

impl TryFrom<v1::OutputSignal> for OutputSignal {
    type Error = WireError;
    fn try_from(s: v1::OutputSignal) -> Result<Self, WireError> {
        use v1::output_signal::Kind;
        Ok(match need(s.kind, "output_signal.kind")? {
            Kind::PlanFound(p) => OutputSignal::PlanFound {
                individual: p.individual,
                generation: p.generation,
                cost: p.cost,
                plan: p.plan,
            },
            Kind::Migrants(m) => OutputSignal::Migrants {
                generation: m.generation,
                migrants: migrants_from_wire(m.migrants)?,
            },
            Kind::ConflictDeltas(c) => OutputSignal::ConflictDeltas {
                generation: c.generation,
                events: events_from_wire(c.events)?,
            },
        })
    }
}

impl From<GenerationStats> for v1::GenerationStats {
    fn from(s: GenerationStats) -> Self {
        v1::GenerationStats {
            searched: s.searched,
            memoised: s.memoised,
            skipped: s.skipped,
            genome_len_sum: s.genome_len_sum,
            genome_len_max: s.genome_len_max,
            subspace_sum: s.subspace_sum,
            subspace_max: s.subspace_max,
            effective_sum: s.effective_sum,
            expanded: s.expanded,
            generated: s.generated,
            evaluated: s.evaluated,
            conflicts: s.conflicts,
            conflicted_pairs: s.conflicted_pairs,
            widening: s.widening,
        }
    }
}

impl From<v1::GenerationStats> for GenerationStats {
    fn from(s: v1::GenerationStats) -> Self {
        GenerationStats {
            searched: s.searched,
            memoised: s.memoised,
            skipped: s.skipped,
            genome_len_sum: s.genome_len_sum,
            genome_len_max: s.genome_len_max,
            subspace_sum: s.subspace_sum,
            subspace_max: s.subspace_max,
            effective_sum: s.effective_sum,
            expanded: s.expanded,
            generated: s.generated,
            evaluated: s.evaluated,
            conflicts: s.conflicts,
            conflicted_pairs: s.conflicted_pairs,
            widening: s.widening,
        }
    }
}

impl From<IslandReport> for v1::IslandReport {
    fn from(r: IslandReport) -> Self {
        v1::IslandReport {
            island: r.island,
            generation: r.generation,
            outputs: r.outputs.into_iter().map(Into::into).collect(),
            stats: Some(r.stats.into()),
        }
    }
}

impl TryFrom<v1::IslandReport> for IslandReport {
    type Error = WireError;
    fn try_from(r: v1::IslandReport) -> Result<Self, WireError> {
        Ok(IslandReport {
            island: r.island,
            generation: r.generation,
            outputs: r
                .outputs
                .into_iter()
                .map(OutputSignal::try_from)
                .collect::<Result<_, _>>()?,
            stats: need(r.stats, "island_report.stats")?.into(),
        })
    }
}

/// The wire step for `job_id`: a generation step for `islands` and their mail.
pub fn step_to_wire(
    job_id: &str,
    step: &GenerationStep,
    islands: &[u32],
    mail: Mailbox,
) -> v1::Step {
    v1::Step {
        islands: islands.to_vec(),
        job_id: job_id.to_string(),
        generation: step.generation,
        bound: step.bound,
        time_left_ms: step.time_left.map(|t| t.as_millis() as u64),
        mail: mail
            .into_iter()
            .map(|(island, signals)| v1::IslandMail {
                island,
                signals: signals.into_iter().map(Into::into).collect(),
            })
            .collect(),
    }
}

/// A wire step back as the core's step and mailbox (the island list stays in `s.islands`).
pub fn step_from_wire(s: &v1::Step) -> Result<(GenerationStep, Mailbox), WireError> {
    let step = GenerationStep {
        generation: s.generation,
        bound: s.bound,
        time_left: s.time_left_ms.map(Duration::from_millis),
    };
    let mut mail = Mailbox::new();
    for m in &s.mail {
        if !s.islands.contains(&m.island) {
            return Err(WireError::Invalid {
                field: "step.mail",
                reason: format!("mail for island {}, which the step does not run", m.island),
            });
        }
        let signals = m
            .signals
            .iter()
            .cloned()
            .map(InputSignal::try_from)
            .collect::<Result<Vec<_>, _>>()?;
        if mail.insert(m.island, signals).is_some() {
            return Err(WireError::Invalid {
                field: "step.mail",
                reason: format!("island {} appears twice", m.island),
            });
        }
    }
    Ok((step, mail))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fitness(score: u32) -> Fitness {
        Fitness {
            unsolved: score.is_multiple_of(2),
            score,
            subspace: 17,
        }
    }

    fn migrants() -> Vec<Migrant> {
        vec![
            Migrant {
                genome: vec![3, 1, 4],
                fitness: fitness(5),
            },
            Migrant {
                genome: vec![],
                fitness: Fitness::UNKNOWN,
            },
        ]
    }

    fn events() -> Vec<ConflictEvent> {
        vec![
            ConflictEvent::new(9, 2).unwrap(),
            ConflictEvent::new(0, u32::MAX).unwrap(),
        ]
    }

    /// Every variant of both directions, so a new variant without a wire form fails to
    /// compile here (the matches are exhaustive) and a changed field fails the round trip.
    fn every_input() -> Vec<InputSignal> {
        let all = vec![
            InputSignal::Migrants {
                from: 3,
                generation: 11,
                migrants: migrants(),
            },
            InputSignal::ConflictDeltas {
                from: 1,
                generation: 2,
                events: events(),
            },
            InputSignal::Bound { value: 42 },
            InputSignal::Stop,
        ];
        for s in &all {
            match s {
                InputSignal::Migrants { .. }
                | InputSignal::ConflictDeltas { .. }
                | InputSignal::Bound { .. }
                | InputSignal::Stop => {}
            }
        }
        all
    }

    fn every_output() -> Vec<OutputSignal> {
        let all = vec![
            OutputSignal::PlanFound {
                individual: 7,
                generation: 3,
                cost: 12,
                plan: vec![5, 0, 5],
            },
            OutputSignal::Migrants {
                generation: 9,
                migrants: migrants(),
            },
            OutputSignal::ConflictDeltas {
                generation: 4,
                events: events(),
            },
        ];
        for s in &all {
            match s {
                OutputSignal::PlanFound { .. }
                | OutputSignal::Migrants { .. }
                | OutputSignal::ConflictDeltas { .. } => {}
            }
        }
        all
    }

    #[test]
    fn every_signal_survives_the_wire() {
        use prost::Message;
        for s in every_input() {
            let bytes = v1::InputSignal::from(s.clone()).encode_to_vec();
            let back = InputSignal::try_from(v1::InputSignal::decode(&bytes[..]).unwrap());
            assert_eq!(back.unwrap(), s);
        }
        for s in every_output() {
            let bytes = v1::OutputSignal::from(s.clone()).encode_to_vec();
            let back = OutputSignal::try_from(v1::OutputSignal::decode(&bytes[..]).unwrap());
            assert_eq!(back.unwrap(), s);
        }
    }

    #[test]
    fn reports_and_steps_survive_the_wire() {
        use prost::Message;
        let report = IslandReport {
            island: 5,
            generation: 8,
            outputs: every_output(),
            stats: GenerationStats {
                searched: 1,
                memoised: 2,
                skipped: 3,
                genome_len_sum: 4,
                genome_len_max: 5,
                subspace_sum: 6,
                subspace_max: 7,
                effective_sum: 8,
                expanded: 9,
                generated: 10,
                evaluated: 11,
                conflicts: 12,
                conflicted_pairs: 13,
                widening: 14,
            },
        };
        let bytes = v1::IslandReport::from(report.clone()).encode_to_vec();
        let back = IslandReport::try_from(v1::IslandReport::decode(&bytes[..]).unwrap());
        assert_eq!(back.unwrap(), report);

        let step = GenerationStep {
            generation: 6,
            bound: u32::MAX,
            time_left: Some(Duration::from_millis(1500)),
        };
        let mail: Mailbox = [(0, every_input()), (4, Vec::new())].into_iter().collect();
        let wire = step_to_wire("job-1", &step, &[0, 4, 7], mail.clone());
        let bytes = wire.encode_to_vec();
        let decoded = v1::Step::decode(&bytes[..]).unwrap();
        assert_eq!(decoded.islands, vec![0, 4, 7]);
        let (s2, m2) = step_from_wire(&decoded).unwrap();
        assert_eq!((s2, m2), (step, mail));
    }

    #[test]
    fn malformed_messages_are_rejected_with_the_field() {
        let empty = v1::InputSignal { kind: None };
        assert_eq!(
            InputSignal::try_from(empty).unwrap_err(),
            WireError::Missing("input_signal.kind")
        );
        let unordered = v1::OutputSignal {
            kind: Some(v1::output_signal::Kind::ConflictDeltas(
                v1::ConflictDeltasOut {
                    generation: 1,
                    events: vec![v1::ConflictEvent {
                        first: 4,
                        second: 4,
                    }],
                },
            )),
        };
        assert!(matches!(
            OutputSignal::try_from(unordered),
            Err(WireError::Invalid {
                field: "conflict_event",
                ..
            })
        ));
        let no_stats = v1::IslandReport {
            island: 0,
            generation: 1,
            outputs: vec![],
            stats: None,
        };
        assert!(IslandReport::try_from(no_stats).is_err());
        let twice = v1::Step {
            job_id: "j".into(),
            generation: 1,
            bound: 0,
            time_left_ms: None,
            islands: vec![2],
            mail: vec![
                v1::IslandMail {
                    island: 2,
                    signals: vec![],
                },
                v1::IslandMail {
                    island: 2,
                    signals: vec![],
                },
            ],
        };
        assert!(step_from_wire(&twice).is_err());
    }
}
