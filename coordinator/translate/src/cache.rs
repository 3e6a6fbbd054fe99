//! The completion cache: SQLite (bundled) at `<cache dir>/completions.sqlite`.
//!
//! Table `completions(key, value)`: the key is the sha256 of a canonical JSON of everything
//! that determines an answer — backend, model identity (the GGUF file's sha256, or the served
//! model's name and URL), the messages, the grammar, the token cap, temperature and seed — and
//! the value the [`Completion`] as JSON. So no sweep asks the same question twice, and a
//! changed model file never answers from another model's entries.
//!
//! Table `file_hashes(path, size, mtime, sha256)` memoises model-file hashes (hashing a
//! multi-gigabyte GGUF takes seconds; its size and mtime tell when to hash again).

use crate::backend::{Completion, CompletionRequest};
use crate::error::TranslateError;
use crate::models::{hex, sha256_file};
use rusqlite::{params, Connection, OptionalExtension};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::time::UNIX_EPOCH;

/// An open cache.
pub struct CompletionCache {
    db: Connection,
    path: PathBuf,
}

impl std::fmt::Debug for CompletionCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "CompletionCache({})", self.path.display())
    }
}

fn err(e: impl std::fmt::Display) -> TranslateError {
    TranslateError::Cache(e.to_string())
}

impl CompletionCache {
    /// Opens (creating) the cache at `path`.
    pub fn open(path: &Path) -> Result<CompletionCache, TranslateError> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| err(format!("{}: {e}", dir.display())))?;
        }
        let db = Connection::open(path).map_err(|e| err(format!("{}: {e}", path.display())))?;
        // Several processes of a sweep may share the file.
        db.busy_timeout(std::time::Duration::from_secs(10))
            .map_err(err)?;
        db.execute_batch(
            "PRAGMA journal_mode=WAL;
             CREATE TABLE IF NOT EXISTS completions (key TEXT PRIMARY KEY, value TEXT NOT NULL);
             CREATE TABLE IF NOT EXISTS file_hashes (path TEXT PRIMARY KEY, size INTEGER NOT NULL,
                 mtime INTEGER NOT NULL, sha256 TEXT NOT NULL);",
        )
        .map_err(|e| err(format!("{}: {e}", path.display())))?;
        Ok(CompletionCache {
            db,
            path: path.to_path_buf(),
        })
    }

    /// The default location under the user's cache directory.
    pub fn default_path() -> PathBuf {
        crate::models::cache_dir().join("completions.sqlite")
    }

    /// The key of a request to a model.
    pub fn key(backend: &str, model_id: &str, request: &CompletionRequest<'_>) -> String {
        let canonical = serde_json::json!({
            "backend": backend,
            "model": model_id,
            "messages": request.prompt.messages,
            "grammar": request.grammar,
            "max_tokens": request.max_tokens,
            "temperature": request.temperature,
            "seed": request.seed,
        });
        hex(&Sha256::digest(canonical.to_string().as_bytes()))
    }

    /// A stored completion.
    pub fn get(&self, key: &str) -> Result<Option<Completion>, TranslateError> {
        let v: Option<String> = self
            .db
            .query_row(
                "SELECT value FROM completions WHERE key = ?1",
                params![key],
                |r| r.get(0),
            )
            .optional()
            .map_err(err)?;
        // An entry that no longer reads (written by another version) is a miss, not an error.
        Ok(v.and_then(|s| serde_json::from_str::<Completion>(&s).ok()))
    }

    /// Stores a completion.
    pub fn put(&self, key: &str, c: &Completion) -> Result<(), TranslateError> {
        let v = serde_json::to_string(c).map_err(err)?;
        self.db
            .execute(
                "INSERT OR REPLACE INTO completions (key, value) VALUES (?1, ?2)",
                params![key, v],
            )
            .map_err(err)?;
        Ok(())
    }

    /// The sha256 of a file, from the memo when its size and mtime are unchanged.
    pub fn file_hash(&self, path: &Path) -> Result<String, TranslateError> {
        let meta = std::fs::metadata(path)
            .map_err(|e| TranslateError::Model(format!("{}: {e}", path.display())))?;
        let size = meta.len() as i64;
        let mtime = meta
            .modified()
            .ok()
            .and_then(|t| t.duration_since(UNIX_EPOCH).ok())
            .map(|d| d.as_nanos() as i64)
            .unwrap_or(0);
        let name = path
            .canonicalize()
            .unwrap_or_else(|_| path.to_path_buf())
            .display()
            .to_string();
        let known: Option<(i64, i64, String)> = self
            .db
            .query_row(
                "SELECT size, mtime, sha256 FROM file_hashes WHERE path = ?1",
                params![name],
                |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
            )
            .optional()
            .map_err(err)?;
        if let Some((s, m, h)) = known {
            if s == size && m == mtime {
                return Ok(h);
            }
        }
        let h = sha256_file(path)
            .map_err(|e| TranslateError::Model(format!("{}: {e}", path.display())))?;
        self.db
            .execute(
                "INSERT OR REPLACE INTO file_hashes (path, size, mtime, sha256) VALUES (?1, ?2, ?3, ?4)",
                params![name, size, mtime, h],
            )
            .map_err(err)?;
        Ok(h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::FinishReason;
    use crate::prompt::Prompt;
    use crate::target::TargetDomain;
    use std::time::Instant;

    fn completion(text: &str) -> Completion {
        Completion {
            text: text.into(),
            prompt_tokens: 10,
            completion_tokens: 3,
            finish: FinishReason::Stop,
            prompt_seconds: 0.1,
            generation_seconds: 0.2,
            reused_prompt_tokens: 0,
            cached: false,
        }
    }

    #[test]
    fn keys_separate_every_parameter_and_entries_survive_reopening() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.sqlite");
        let domain = TargetDomain::builtin(plahx_domains::Domain::Blocks);
        let p1 = Prompt::few_shot("s".into(), &[], "q1");
        let p2 = Prompt::few_shot("s".into(), &[], "q2");
        let key = |backend: &str, model: &str, p: &Prompt, grammar: Option<&str>, t: f32| {
            let request = CompletionRequest {
                prompt: p,
                grammar,
                max_tokens: 64,
                temperature: t,
                seed: 0,
                deadline: Instant::now(),
                cancel: None,
                domain: &domain,
                truth: None,
            };
            CompletionCache::key(backend, model, &request)
        };
        let k = key("embedded", "abc", &p1, None, 0.0);
        let others = [
            key("embedded", "abd", &p1, None, 0.0),
            key("openai", "abc", &p1, None, 0.0),
            key("embedded", "abc", &p2, None, 0.0),
            key("embedded", "abc", &p1, Some("root ::= \"x\""), 0.0),
            key("embedded", "abc", &p1, None, 0.5),
        ];
        assert!(others.iter().all(|o| *o != k));
        {
            let c = CompletionCache::open(&path).unwrap();
            assert_eq!(c.get(&k).unwrap(), None);
            c.put(&k, &completion("(:objects)")).unwrap();
        }
        let c = CompletionCache::open(&path).unwrap();
        assert_eq!(c.get(&k).unwrap().unwrap().text, "(:objects)");
        assert_eq!(c.get(&others[0]).unwrap(), None);
    }

    #[test]
    fn file_hashes_follow_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let c = CompletionCache::open(&dir.path().join("c.sqlite")).unwrap();
        let f = dir.path().join("m.gguf");
        std::fs::write(&f, b"one").unwrap();
        let h1 = c.file_hash(&f).unwrap();
        assert_eq!(h1, sha256_file(&f).unwrap());
        std::fs::write(&f, b"two, longer").unwrap();
        assert_ne!(c.file_hash(&f).unwrap(), h1);
    }
}
