//! A small safe layer over llama.cpp's C API (`llama-cpp-sys-2`), exactly what the embedded
//! backend needs: load a GGUF, render a chat template, tokenize, evaluate batches into the KV
//! cache, trim the cache to a prefix, and sample (greedy or seeded, optionally under a GBNF
//! grammar).
//!
//! Why not the `llama-cpp-2` crate: it enables `llama-cpp-sys-2`'s default features, which
//! build llama.cpp's `common` library (chat parsers, Jinja, JSON, an HTTP client) — about a
//! third of the C++ build, and none of it used here. Depending on `llama-cpp-sys-2` with its
//! default features off builds only ggml and libllama.
//!
//! Ownership: [`Model`] owns a `llama_model`; [`Context`] borrows its model (`'m`) and owns a
//! `llama_context` plus the [`Abort`] state its abort callback reads, so a long prompt
//! evaluation stops at the wall-clock cap or on Ctrl-C; [`Batch`] owns a `llama_batch`;
//! [`Sampler`] owns a sampler chain. None of them is `Send`: they live on one worker thread.

use llama_cpp_sys_2 as sys;
use std::ffi::{c_char, c_void, CStr, CString};
use std::marker::PhantomData;
use std::path::Path;
use std::ptr::NonNull;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Instant;

/// A token id of the model's vocabulary.
pub type Token = sys::llama_token;

/// Initialises llama.cpp once per process and routes its log to `tracing`.
fn init_backend() {
    static INIT: OnceLock<()> = OnceLock::new();
    INIT.get_or_init(|| {
        // SAFETY: called once, before any other llama.cpp function; the callback is a plain
        // function that only reads its arguments.
        unsafe {
            sys::llama_log_set(Some(log_to_tracing), std::ptr::null_mut());
            sys::llama_backend_init();
        }
    });
}

/// llama.cpp's log sink: errors as warnings (a refused grammar says why here), the rest at
/// debug level (model loading is chatty).
unsafe extern "C" fn log_to_tracing(
    level: sys::ggml_log_level,
    text: *const c_char,
    _: *mut c_void,
) {
    if text.is_null() {
        return;
    }
    // SAFETY: llama.cpp passes a NUL-terminated string valid for the call.
    let line = unsafe { CStr::from_ptr(text) }.to_string_lossy();
    let line = line.trim_end();
    if line.is_empty() {
        return;
    }
    if level == sys::GGML_LOG_LEVEL_ERROR {
        tracing::warn!(target: "llama.cpp", "{line}");
    } else {
        tracing::debug!(target: "llama.cpp", "{line}");
    }
}

/// A loaded GGUF model.
pub struct Model {
    raw: NonNull<sys::llama_model>,
}

impl Model {
    /// Loads `path` on the CPU.
    pub fn load(path: &Path) -> Result<Model, String> {
        init_backend();
        let c_path = CString::new(path.to_string_lossy().as_bytes())
            .map_err(|_| format!("{}: the path contains a NUL byte", path.display()))?;
        // SAFETY: default parameters; the path is a valid C string for the call.
        let raw = unsafe {
            let params = sys::llama_model_default_params();
            sys::llama_model_load_from_file(c_path.as_ptr(), params)
        };
        NonNull::new(raw)
            .map(|raw| Model { raw })
            .ok_or_else(|| format!("llama.cpp cannot load {} as a GGUF model", path.display()))
    }

    fn vocab(&self) -> *const sys::llama_vocab {
        // SAFETY: the model is alive; the vocabulary lives as long as the model.
        unsafe { sys::llama_model_get_vocab(self.raw.as_ptr()) }
    }

    /// The context length the model was trained with.
    pub fn n_ctx_train(&self) -> usize {
        // SAFETY: the model is alive.
        let n = unsafe { sys::llama_model_n_ctx_train(self.raw.as_ptr()) };
        usize::try_from(n).unwrap_or(0)
    }

    /// The model's default chat template, if its GGUF has one.
    pub fn chat_template(&self) -> Option<CString> {
        // SAFETY: the model is alive; a null name asks for the default template, and the
        // returned string (owned by the model) is copied at once.
        unsafe {
            let t = sys::llama_model_chat_template(self.raw.as_ptr(), std::ptr::null());
            (!t.is_null()).then(|| CStr::from_ptr(t).to_owned())
        }
    }

    /// Renders `(role, content)` messages with `template`, ending with the assistant's turn.
    pub fn apply_chat_template(
        &self,
        template: &CStr,
        messages: &[(&str, &str)],
    ) -> Result<String, String> {
        let owned: Vec<(CString, CString)> = messages
            .iter()
            .map(|(role, content)| Ok((c_string(role)?, c_string(content)?)))
            .collect::<Result<_, String>>()?;
        let chat: Vec<sys::llama_chat_message> = owned
            .iter()
            .map(|(role, content)| sys::llama_chat_message {
                role: role.as_ptr(),
                content: content.as_ptr(),
            })
            .collect();
        let total: usize = messages.iter().map(|(r, c)| r.len() + c.len()).sum();
        let mut buf: Vec<u8> = vec![0; 2 * total + 256];
        loop {
            let capacity = i32::try_from(buf.len()).map_err(|_| "the prompt is too long")?;
            // SAFETY: `chat` points into `owned`, alive here; `buf` has `capacity` bytes.
            let n = unsafe {
                sys::llama_chat_apply_template(
                    template.as_ptr(),
                    chat.as_ptr(),
                    chat.len(),
                    true,
                    buf.as_mut_ptr().cast::<c_char>(),
                    capacity,
                )
            };
            let n = usize::try_from(n)
                .map_err(|_| "llama.cpp does not support the model's chat template".to_string())?;
            if n <= buf.len() {
                buf.truncate(n);
                return String::from_utf8(buf)
                    .map_err(|_| "the chat template produced invalid UTF-8".into());
            }
            buf.resize(n, 0);
        }
    }

    /// Tokenizes `text`, adding the model's begin-of-text token if it uses one and parsing
    /// special tokens (the chat template's markers).
    pub fn tokenize(&self, text: &str) -> Result<Vec<Token>, String> {
        let len = i32::try_from(text.len()).map_err(|_| "the prompt is too long")?;
        let mut tokens: Vec<Token> = vec![0; text.len() + 2];
        loop {
            let capacity = i32::try_from(tokens.len()).map_err(|_| "the prompt is too long")?;
            // SAFETY: `text` has `len` bytes; `tokens` has room for `capacity` tokens.
            let n = unsafe {
                sys::llama_tokenize(
                    self.vocab(),
                    text.as_ptr().cast::<c_char>(),
                    len,
                    tokens.as_mut_ptr(),
                    capacity,
                    true,
                    true,
                )
            };
            if n >= 0 {
                tokens.truncate(n as usize);
                return Ok(tokens);
            }
            if n == i32::MIN {
                return Err("the prompt has too many tokens for llama.cpp".into());
            }
            // A negative count is the number of tokens needed.
            tokens.resize(n.unsigned_abs() as usize, 0);
        }
    }

    /// The bytes `token` stands for (special tokens render as nothing).
    pub fn piece(&self, token: Token) -> Vec<u8> {
        let mut buf: Vec<u8> = vec![0; 32];
        loop {
            // SAFETY: `buf` has `buf.len()` bytes.
            let n = unsafe {
                sys::llama_token_to_piece(
                    self.vocab(),
                    token,
                    buf.as_mut_ptr().cast::<c_char>(),
                    buf.len() as i32,
                    0,
                    false,
                )
            };
            if n >= 0 {
                buf.truncate(n as usize);
                return buf;
            }
            buf.resize(n.unsigned_abs() as usize, 0);
        }
    }

    /// Whether `token` ends generation (end of turn, end of text).
    pub fn is_end_of_generation(&self, token: Token) -> bool {
        // SAFETY: the vocabulary is alive; any token id is accepted.
        unsafe { sys::llama_vocab_is_eog(self.vocab(), token) }
    }
}

impl Drop for Model {
    fn drop(&mut self) {
        // SAFETY: the model is freed once; contexts borrowing it are gone (lifetimes).
        unsafe { sys::llama_model_free(self.raw.as_ptr()) }
    }
}

fn c_string(s: &str) -> Result<CString, String> {
    CString::new(s).map_err(|_| "a message contains a NUL byte".to_string())
}

/// What the abort callback reads while llama.cpp evaluates a batch.
#[derive(Default)]
pub struct Abort {
    state: Mutex<AbortState>,
}

#[derive(Default)]
struct AbortState {
    deadline: Option<Instant>,
    cancel: Option<Arc<AtomicBool>>,
}

impl Abort {
    /// Sets the deadline and Ctrl-C flag for the evaluations that follow.
    pub fn arm(&self, deadline: Instant, cancel: Option<Arc<AtomicBool>>) {
        *self.state.lock().unwrap_or_else(|e| e.into_inner()) = AbortState {
            deadline: Some(deadline),
            cancel,
        };
    }

    /// Whether the current evaluation should stop.
    pub fn due(&self) -> bool {
        let s = self.state.lock().unwrap_or_else(|e| e.into_inner());
        s.deadline.is_some_and(|d| Instant::now() >= d)
            || s.cancel.as_ref().is_some_and(|c| c.load(Ordering::Relaxed))
    }
}

unsafe extern "C" fn abort_requested(data: *mut c_void) -> bool {
    // SAFETY: `data` is the `Abort` boxed inside the context that registered this callback,
    // which outlives the context.
    let abort = unsafe { &*data.cast::<Abort>() };
    abort.due()
}

/// Why a batch was not evaluated.
#[derive(Debug)]
pub enum DecodeError {
    /// The abort callback stopped it (deadline or Ctrl-C).
    Aborted,
    /// llama.cpp failed (for instance, no room in the KV cache), with its return code.
    Failed(i32),
}

/// An inference context on a model, with its KV cache.
pub struct Context<'m> {
    raw: NonNull<sys::llama_context>,
    abort: Box<Abort>,
    n_vocab: usize,
    _model: PhantomData<&'m Model>,
}

impl<'m> Context<'m> {
    /// A context of `n_ctx` tokens evaluating up to `n_batch` tokens per call on `threads`.
    pub fn new(
        model: &'m Model,
        n_ctx: u32,
        n_batch: u32,
        threads: i32,
    ) -> Result<Context<'m>, String> {
        let abort = Box::<Abort>::default();
        // SAFETY: default parameters with sizes and threads set; the abort data pointer is
        // the boxed `Abort`, which the context owns and drops after `llama_free`.
        let raw = unsafe {
            let mut p = sys::llama_context_default_params();
            p.n_ctx = n_ctx;
            p.n_batch = n_batch;
            p.n_ubatch = n_batch;
            p.n_threads = threads;
            p.n_threads_batch = threads;
            p.abort_callback = Some(abort_requested);
            p.abort_callback_data = (&*abort as *const Abort).cast_mut().cast::<c_void>();
            sys::llama_init_from_model(model.raw.as_ptr(), p)
        };
        let raw = NonNull::new(raw).ok_or("llama.cpp cannot create a context")?;
        // SAFETY: the vocabulary lives as long as the model.
        let n_vocab = unsafe { sys::llama_vocab_n_tokens(model.vocab()) }.max(0) as usize;
        Ok(Context {
            raw,
            abort,
            n_vocab,
            _model: PhantomData,
        })
    }

    /// The abort state checked during evaluation.
    pub fn abort(&self) -> &Abort {
        &self.abort
    }

    /// The context size in tokens.
    pub fn n_ctx(&self) -> usize {
        // SAFETY: the context is alive.
        unsafe { sys::llama_n_ctx(self.raw.as_ptr()) as usize }
    }

    /// The logits of the last output of the last decode, one per vocabulary entry.
    pub fn last_logits(&self) -> Result<&[f32], String> {
        // SAFETY: -1 names the last output; llama.cpp returns null when there is none, and
        // otherwise a row of n_vocab floats that stays valid until the next decode, which
        // needs `&mut self`.
        unsafe {
            let row = sys::llama_get_logits_ith(self.raw.as_ptr(), -1);
            if row.is_null() {
                return Err("llama.cpp has no logits to sample from".into());
            }
            Ok(std::slice::from_raw_parts(row, self.n_vocab))
        }
    }

    /// Empties the KV cache.
    pub fn clear(&mut self) {
        // SAFETY: the context and its memory are alive.
        unsafe { sys::llama_memory_clear(sys::llama_get_memory(self.raw.as_ptr()), true) }
    }

    /// Keeps the first `keep` positions of sequence 0 in the KV cache and drops the rest.
    pub fn truncate(&mut self, keep: usize) -> Result<(), String> {
        let p0 = i32::try_from(keep).map_err(|_| "KV cache position out of range")?;
        // SAFETY: the context and its memory are alive; p1 = -1 means "to the end".
        let ok = unsafe {
            sys::llama_memory_seq_rm(sys::llama_get_memory(self.raw.as_ptr()), 0, p0, -1)
        };
        if ok {
            Ok(())
        } else {
            Err("llama.cpp cannot trim the KV cache".into())
        }
    }

    /// Evaluates `batch`, appending it to the KV cache.
    pub fn decode(&mut self, batch: &Batch) -> Result<(), DecodeError> {
        // SAFETY: the context is alive; the batch's arrays hold `n_tokens` valid entries.
        match unsafe { sys::llama_decode(self.raw.as_ptr(), batch.raw) } {
            0 => Ok(()),
            2 => Err(DecodeError::Aborted),
            code => Err(DecodeError::Failed(code)),
        }
    }
}

impl Drop for Context<'_> {
    fn drop(&mut self) {
        // SAFETY: freed once, before the boxed abort state its callback points at.
        unsafe { sys::llama_free(self.raw.as_ptr()) }
    }
}

/// Tokens to evaluate, all in sequence 0.
pub struct Batch {
    raw: sys::llama_batch,
    capacity: usize,
}

impl Batch {
    /// An empty batch with room for `capacity` tokens.
    pub fn new(capacity: usize) -> Batch {
        let n = i32::try_from(capacity.max(1)).unwrap_or(i32::MAX);
        // SAFETY: token batch (no embeddings), one sequence per token.
        let raw = unsafe { sys::llama_batch_init(n, 0, 1) };
        Batch {
            raw,
            capacity: n as usize,
        }
    }

    /// Empties the batch.
    pub fn clear(&mut self) {
        self.raw.n_tokens = 0;
    }

    /// Adds `token` at position `pos`; `logits` asks for its output (to sample from).
    pub fn push(&mut self, token: Token, pos: usize, logits: bool) -> Result<(), String> {
        let i = self.raw.n_tokens as usize;
        if i >= self.capacity {
            return Err(format!("batch full ({} tokens)", self.capacity));
        }
        let pos = i32::try_from(pos).map_err(|_| "token position out of range")?;
        // SAFETY: `i < capacity`, and `llama_batch_init` allocated `capacity` entries in each
        // array and one sequence id per entry.
        unsafe {
            *self.raw.token.add(i) = token;
            *self.raw.pos.add(i) = pos;
            *self.raw.n_seq_id.add(i) = 1;
            *(*self.raw.seq_id.add(i)) = 0;
            *self.raw.logits.add(i) = i8::from(logits);
        }
        self.raw.n_tokens += 1;
        Ok(())
    }
}

impl Drop for Batch {
    fn drop(&mut self) {
        // SAFETY: allocated by `llama_batch_init`, freed once.
        unsafe { sys::llama_batch_free(self.raw) }
    }
}

/// Token selection: greedy or a temperature + seeded draw, optionally under a GBNF grammar.
///
/// Greedy decoding (temperature 0, the default) takes the highest logit and asks the grammar
/// about that one token; only when the grammar refuses it does the whole vocabulary go
/// through the grammar, and the highest allowed logit is taken. That is the token filtering
/// first would pick, at one grammar check per step instead of one per vocabulary entry
/// (49 152 for SmolLM2), which cost more than the model's own forward pass.
/// A draw at a temperature filters first: redrawing after a refusal would bias the draw.
pub struct Sampler {
    grammar: Option<NonNull<sys::llama_sampler>>,
    /// Temperature + seeded draw; `None` is greedy.
    draw: Option<NonNull<sys::llama_sampler>>,
    /// Scratch for whole-vocabulary passes, one entry per token, reused every step.
    candidates: Vec<sys::llama_token_data>,
}

impl Sampler {
    /// Builds the samplers; `grammar` is GBNF text with a `root` rule.
    pub fn new(
        model: &Model,
        grammar: Option<&str>,
        temperature: f32,
        seed: u32,
    ) -> Result<Sampler, String> {
        // SAFETY: the vocabulary lives as long as the model; each sampler created here is
        // owned by `Sampler` (or by the chain it is added to) and freed once in `drop`.
        unsafe {
            let n_vocab = sys::llama_vocab_n_tokens(model.vocab()).max(0) as usize;
            let mut sampler = Sampler {
                grammar: None,
                draw: None,
                candidates: Vec::with_capacity(n_vocab),
            };
            if let Some(g) = grammar {
                let text = CString::new(g).map_err(|_| "the grammar contains a NUL byte")?;
                let g =
                    sys::llama_sampler_init_grammar(model.vocab(), text.as_ptr(), c"root".as_ptr());
                sampler.grammar = Some(
                    NonNull::new(g).ok_or("llama.cpp refused the grammar (its log says where)")?,
                );
            }
            if temperature > 0.0 {
                let chain =
                    sys::llama_sampler_chain_init(sys::llama_sampler_chain_default_params());
                let chain = NonNull::new(chain).ok_or("llama.cpp cannot create a sampler")?;
                sampler.draw = Some(chain);
                sys::llama_sampler_chain_add(
                    chain.as_ptr(),
                    sys::llama_sampler_init_temp(temperature),
                );
                sys::llama_sampler_chain_add(chain.as_ptr(), sys::llama_sampler_init_dist(seed));
            }
            Ok(sampler)
        }
    }

    /// Picks (and accepts, advancing the grammar) a token from the last evaluated output.
    pub fn sample(&mut self, ctx: &Context<'_>) -> Result<Token, String> {
        let logits = ctx.last_logits()?;
        let token = match self.draw {
            None => self.greedy(logits),
            Some(draw) => {
                self.fill(logits);
                if let Some(g) = self.grammar {
                    self.apply(g);
                }
                self.apply(draw)
            }
        }
        .ok_or("the grammar allows no token here")?;
        // SAFETY: the samplers are alive; accepting advances the grammar's parse state.
        unsafe {
            if let Some(g) = self.grammar {
                sys::llama_sampler_accept(g.as_ptr(), token);
            }
            if let Some(d) = self.draw {
                sys::llama_sampler_accept(d.as_ptr(), token);
            }
        }
        Ok(token)
    }

    fn greedy(&mut self, logits: &[f32]) -> Option<Token> {
        let best = argmax(logits.iter().copied().enumerate())? as Token;
        let Some(g) = self.grammar else {
            return Some(best);
        };
        let mut one = [sys::llama_token_data {
            id: best,
            logit: logits[best as usize],
            p: 0.0,
        }];
        run_sampler(g, &mut one);
        if one[0].logit > f32::NEG_INFINITY {
            return Some(best);
        }
        self.fill(logits);
        self.apply(g);
        let allowed = self.candidates.iter().map(|c| (c.id as usize, c.logit));
        argmax(allowed.filter(|(_, l)| *l > f32::NEG_INFINITY)).map(|id| id as Token)
    }

    fn fill(&mut self, logits: &[f32]) {
        self.candidates.clear();
        self.candidates
            .extend(
                logits
                    .iter()
                    .enumerate()
                    .map(|(id, &logit)| sys::llama_token_data {
                        id: id as Token,
                        logit,
                        p: 0.0,
                    }),
            );
    }

    /// Runs `sampler` over the candidates, keeping what it leaves; gives the token a drawing
    /// sampler picked.
    fn apply(&mut self, sampler: NonNull<sys::llama_sampler>) -> Option<Token> {
        let (kept, picked) = run_sampler(sampler, &mut self.candidates);
        self.candidates.truncate(kept);
        picked.and_then(|i| self.candidates.get(i)).map(|c| c.id)
    }
}

/// Runs `sampler` over `data` (it may set logits to -inf, shrink or reorder, never grow);
/// gives how many entries it kept and the index it picked, if it draws.
fn run_sampler(
    sampler: NonNull<sys::llama_sampler>,
    data: &mut [sys::llama_token_data],
) -> (usize, Option<usize>) {
    let mut array = sys::llama_token_data_array {
        data: data.as_mut_ptr(),
        size: data.len(),
        selected: -1,
        sorted: false,
    };
    // SAFETY: the array covers `data`, alive and unaliased for the call.
    unsafe { sys::llama_sampler_apply(sampler.as_ptr(), &mut array) };
    (
        array.size.min(data.len()),
        usize::try_from(array.selected).ok(),
    )
}

/// The index of the first highest value (llama.cpp's greedy sampler breaks ties the same way).
fn argmax(values: impl Iterator<Item = (usize, f32)>) -> Option<usize> {
    let mut best: Option<(usize, f32)> = None;
    for (i, v) in values {
        if best.is_none_or(|(_, b)| v > b) {
            best = Some((i, v));
        }
    }
    best.map(|(i, _)| i)
}

impl Drop for Sampler {
    fn drop(&mut self) {
        // SAFETY: each sampler is freed once; the draw chain frees the samplers it owns.
        for s in [self.grammar, self.draw].into_iter().flatten() {
            unsafe { sys::llama_sampler_free(s.as_ptr()) }
        }
    }
}
