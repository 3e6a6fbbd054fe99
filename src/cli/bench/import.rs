//! `plahx bench import-saycanpay`: SayCanPay episodes as PDDL problems and validated plans.

use crate::cli::Exit;
use clap::Args;
use plahx_core::pddl::SourceFile;
use plahx_domains::import::{import_file, write_import, ImportSummary};
use plahx_domains::Domain;
use std::path::PathBuf;

#[derive(Args, Debug)]
#[command(
    after_help = "Writes DIR/domain.pddl, DIR/index.jsonl and per episode \
DIR/<id>/{problem.pddl, task.txt, abstraction.txt, oracle.plan}. Every episode is reported in \
index.jsonl; one that cannot be read, translated or validated has an `error`, and the command \
then exits with 1."
)]
pub struct ImportArgs {
    /// A SayCanPay oracle-plans file.
    file: PathBuf,
    /// grippers (babyai-pickup), rearrangement (ravens-put-block-in-bowl) or hanoi
    /// (ravens-towers-of-hanoi-seq).
    #[arg(long)]
    domain: Domain,
    /// Output directory.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

pub fn run(a: ImportArgs) -> Exit {
    if a.domain == Domain::Blocks {
        eprintln!(
            "error: SayCanPay has no Blocks episodes (expected grippers, rearrangement or hanoi)"
        );
        return Exit::InputError;
    }
    let src = match SourceFile::read(&a.file) {
        Ok(s) => s,
        Err(d) => {
            eprintln!("{d}");
            return Exit::InputError;
        }
    };
    let episodes = import_file(&src, a.domain);
    if let Err(e) = write_import(&a.out, a.domain, &episodes) {
        eprintln!("error: cannot write {}: {e}", a.out.display());
        return Exit::Failure;
    }
    for e in episodes.iter().filter_map(|e| e.error.as_ref()) {
        eprintln!("error: {e}");
    }
    let s = ImportSummary::of(&episodes);
    println!("{}: {s}", a.file.display());
    if s.errors > 0 || s.episodes == 0 {
        if s.episodes == 0 {
            eprintln!("error: {} holds no episode", a.file.display());
        }
        Exit::Failure
    } else {
        Exit::Success
    }
}
