//! The predefined domain a task is translated into: one of the benchmark's four, or any PDDL
//! domain file. It carries the checked model (for `abstraction::check` and the grammar), the
//! PDDL text (embedded in problems, shown to the baselines) and, for the benchmark domains,
//! which one it is (for demonstrations and the oracle's reader).

use crate::error::TranslateError;
use plahx_core::pddl::{parse_domain, DomainModel, SourceFile};
use plahx_domains::Domain;
use std::path::Path;

/// A domain to translate into.
#[derive(Clone, Debug)]
pub struct TargetDomain {
    /// The PDDL domain name.
    pub name: String,
    /// The domain file's text.
    pub pddl: String,
    /// The checked model.
    pub model: DomainModel,
    /// Set for the benchmark's four domains.
    pub builtin: Option<Domain>,
}

impl TargetDomain {
    /// One of the benchmark's domains.
    ///
    /// ```
    /// let d = plahx_translate::TargetDomain::builtin(plahx_domains::Domain::Blocks);
    /// assert_eq!(d.name, "blocks");
    /// ```
    pub fn builtin(domain: Domain) -> TargetDomain {
        TargetDomain {
            name: domain.name().to_string(),
            pddl: domain.pddl().to_string(),
            model: domain.model().clone(),
            builtin: Some(domain),
        }
    }

    /// A PDDL domain file, checked.
    pub fn from_file(path: &Path) -> Result<TargetDomain, TranslateError> {
        let src = SourceFile::read(path).map_err(TranslateError::Domain)?;
        Self::from_source(&src)
    }

    /// A PDDL domain text, checked; a benchmark domain's own text is recognised as builtin.
    pub fn from_source(src: &SourceFile) -> Result<TargetDomain, TranslateError> {
        let (model, _warnings) = parse_domain(src).map_err(TranslateError::Domain)?;
        let builtin = Domain::ALL
            .into_iter()
            .find(|d| d.name() == model.name && d.pddl() == src.text());
        Ok(TargetDomain {
            name: model.name.clone(),
            pddl: src.text().to_string(),
            model,
            builtin,
        })
    }

    /// The benchmark domain `name` (`blocksworld` names Blocks too), if it is one.
    ///
    /// ```
    /// use plahx_translate::TargetDomain;
    /// assert_eq!(TargetDomain::benchmark("Blocksworld").unwrap().name, "blocks");
    /// assert!(TargetDomain::benchmark("domain.pddl").is_none());
    /// ```
    pub fn benchmark(name: &str) -> Option<TargetDomain> {
        let alias = match name.trim().to_ascii_lowercase().as_str() {
            "blocksworld" | "blocks-world" | "blocks_world" => "blocks".to_string(),
            _ => name.to_string(),
        };
        alias.parse::<Domain>().ok().map(Self::builtin)
    }

    /// `blocks|hanoi|grippers|rearrangement` (`blocksworld` names Blocks too) or a path to
    /// a domain file.
    ///
    /// ```
    /// use plahx_translate::TargetDomain;
    /// assert_eq!(TargetDomain::resolve("blocksworld").unwrap().name, "blocks");
    /// assert!(TargetDomain::resolve("sokoban").is_err());
    /// ```
    pub fn resolve(spec: &str) -> Result<TargetDomain, TranslateError> {
        match Self::benchmark(spec) {
            Some(d) => Ok(d),
            None if Path::new(spec).is_file() => Self::from_file(Path::new(spec)),
            None => Err(TranslateError::Config(format!(
                "--domain `{spec}` is neither blocks, hanoi, grippers, rearrangement nor a PDDL file"
            ))),
        }
    }

    /// The domain file's text without `;` comments (what the baselines' prompts show: the
    /// comments are documentation for people and would only cost tokens).
    pub fn pddl_without_comments(&self) -> String {
        self.pddl
            .lines()
            .map(|l| match l.find(';') {
                Some(i) => l[..i].trim_end(),
                None => l.trim_end(),
            })
            .filter(|l| !l.trim().is_empty())
            .collect::<Vec<_>>()
            .join("\n")
            + "\n"
    }
}
