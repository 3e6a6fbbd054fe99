//! The prompt 𝒫 = [u₁, z₁, …, u_k, z_k, u_query] as chat messages.
//!
//! A [`Prompt`] is a list of [`Message`]s: one system message (what Z is and the domain's
//! vocabulary: types and predicates with their arities, never the action schemas, which the
//! model does not need to write Z), then each demonstration as a user turn u_i and an
//! assistant turn z_i, then the query as the last user turn. Chat backends send the messages
//! as they are; a backend without a chat template uses [`Prompt::plain`]. Because the
//! demonstrations come first and are the same for every query of a domain, consecutive prompts
//! share a long token prefix, which the embedded backend keeps in its KV cache.
//!
//! A repair round appends the model's previous answer and the error it caused
//! ([`Prompt::with_feedback`]).

use crate::demos::Demonstration;
use crate::target::TargetDomain;
use plahx_core::pddl::DomainModel;
use serde::{Deserialize, Serialize};

/// Who speaks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// The instruction.
    System,
    /// A task (u_i) or a repair request.
    User,
    /// An answer (z_i, or the model's previous completion in a repair round).
    Assistant,
}

impl Role {
    /// The OpenAI / chat-template role name.
    pub fn name(self) -> &'static str {
        match self {
            Role::System => "system",
            Role::User => "user",
            Role::Assistant => "assistant",
        }
    }
}

/// One chat message.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Message {
    /// The speaker.
    pub role: Role,
    /// The text.
    pub content: String,
}

impl Message {
    fn new(role: Role, content: impl Into<String>) -> Message {
        Message {
            role,
            content: content.into(),
        }
    }
}

/// A prompt: system message, demonstrations, query (and repair turns).
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Prompt {
    /// The messages in order; the last is a user turn.
    pub messages: Vec<Message>,
}

impl Prompt {
    /// A prompt from an instruction, (question, answer) demonstrations and the query.
    pub fn few_shot(system: String, shots: &[(String, String)], query: &str) -> Prompt {
        let mut messages = vec![Message::new(Role::System, system)];
        for (u, z) in shots {
            messages.push(Message::new(Role::User, u.clone()));
            messages.push(Message::new(Role::Assistant, z.clone()));
        }
        messages.push(Message::new(Role::User, query));
        Prompt { messages }
    }

    /// This prompt followed by the model's answer and a request to correct it.
    pub fn with_feedback(&self, answer: &str, feedback: &str) -> Prompt {
        let mut p = self.clone();
        p.messages.push(Message::new(Role::Assistant, answer));
        p.messages.push(Message::new(
            Role::User,
            format!("{feedback}\nWrite the corrected answer in full, and nothing else."),
        ));
        p
    }

    /// The prompt as one text, for models without a chat template.
    ///
    /// ```
    /// use plahx_translate::prompt::Prompt;
    /// let p = Prompt::few_shot("Translate.".into(), &[("u1".into(), "z1".into())], "u2");
    /// assert_eq!(p.plain(), "Translate.\n\nTask:\nu1\nAnswer:\nz1\n\nTask:\nu2\nAnswer:\n");
    /// ```
    pub fn plain(&self) -> String {
        let mut s = String::new();
        for m in &self.messages {
            match m.role {
                Role::System => {
                    s.push_str(&m.content);
                    s.push_str("\n\n");
                }
                Role::User => {
                    s.push_str("Task:\n");
                    s.push_str(&m.content);
                    s.push_str("\nAnswer:\n");
                }
                Role::Assistant => {
                    s.push_str(&m.content);
                    s.push_str("\n\n");
                }
            }
        }
        s
    }

    /// The query (the last user turn).
    pub fn query(&self) -> &str {
        self.messages
            .iter()
            .rev()
            .find(|m| m.role == Role::User)
            .map(|m| m.content.as_str())
            .unwrap_or("")
    }
}

/// `(pred ?a - t1 ?b - t2)` for every predicate, and the types, as the system message lists
/// them.
pub fn vocabulary(model: &DomainModel) -> String {
    let types: Vec<&str> = model
        .types
        .iter()
        .map(|t| t.name.as_str())
        .filter(|t| *t != "object")
        .collect();
    let mut s = format!("Types: {}.\nPredicates:", types.join(", "));
    for p in &model.predicates {
        s.push_str(&format!(" ({}", p.name));
        for (i, alternatives) in p.params.iter().enumerate() {
            let names: Vec<&str> = alternatives
                .iter()
                .map(|&t| model.types[t as usize].name.as_str())
                .collect();
            let ty = if names.len() == 1 {
                names[0].to_string()
            } else {
                format!("(either {})", names.join(" "))
            };
            s.push_str(&format!(" ?{} - {ty}", (b'a' + i as u8) as char));
        }
        s.push(')');
    }
    if !model.constants.is_empty() {
        let names: Vec<&str> = model.constants.iter().map(|c| c.name.as_str()).collect();
        s.push_str(&format!(
            "\nConstants (never declare them): {}.",
            names.join(" ")
        ));
    }
    s
}

/// PLAHX's prompt: the demonstrations as (u_i, z_i), the query u_query.
///
/// ```
/// use plahx_translate::{demos::train_split, prompt::abstraction_prompt, TargetDomain};
/// let d = TargetDomain::builtin(plahx_domains::Domain::Blocks);
/// let shots = train_split(&d, 1, &Default::default()).unwrap();
/// let p = abstraction_prompt(&d, &shots, "[Goal] Stack 2 red blocks.");
/// assert_eq!(p.messages.len(), 4);
/// assert!(p.messages[0].content.contains("(on ?a - block ?b - block)"));
/// ```
pub fn abstraction_prompt(domain: &TargetDomain, shots: &[Demonstration], query: &str) -> Prompt {
    abstraction_prompt_with(domain, shots, query, false)
}

/// [`abstraction_prompt`], optionally telling the model that facts the others determine may
/// be left out (fewer-facts mode: the demonstrations then leave them out too).
pub fn abstraction_prompt_with(
    domain: &TargetDomain,
    shots: &[Demonstration],
    query: &str,
    fewer_facts: bool,
) -> Prompt {
    let init = if fewer_facts {
        "the atoms true at the start (atoms that follow from the others, such as a block being \
         clear or the hand being empty, may be left out)"
    } else {
        "every atom true at the start"
    };
    let system = format!(
        "You translate a robot task written in English into its minimal abstraction Z for the \
         PDDL domain `{}`. Z is exactly three lines: (:objects NAME ... - TYPE ...), then \
         (:init ATOM ...) with {init}, then (:goal ATOM ...) with the \
         atoms the task asks for.\n{}\nAnswer with Z only.",
        domain.name,
        vocabulary(&domain.model)
    );
    let pairs: Vec<(String, String)> = shots
        .iter()
        .map(|d| (d.text.clone(), d.z.trim_end().to_string()))
        .collect();
    Prompt::few_shot(system, &pairs, query)
}
