//! Persistent on-disk cache of evaluation outcomes.
//!
//! **Key.** `blake3(tag, CACHE_FORMAT_VERSION, problem.context_key(), canonical JSON of the
//! design)` in hex, each part length-prefixed. The canonical JSON sorts object keys and uses
//! serde_json's shortest round-trip float formatting, so the key does not depend on field order
//! or on serde_json's `preserve_order` feature. Because the context key carries the model
//! parameters, scenario and engine version, a changed model never reuses stale results.
//!
//! **Layout.** One file per entry, `<dir>/<first 2 hex>/<key>.json` (a design's outcome) or
//! `<key>.verdict.json` (the static screen's rejection of the design, kept so that a later run
//! need not screen it again), holding
//! `{format_version, key, checksum, payload}` where `payload` is the outcome's JSON text and
//! `checksum` is the blake3 of that text. A `CACHEDIR.TAG` marks the directory for backup tools.
//!
//! **Writes** go to a unique temporary file in the shard directory and are renamed over the
//! entry (atomic on POSIX), under an exclusive [`File::lock`] on the shard's `.lock` file so two
//! processes sharing a cache never interleave writes. Readers need no lock: they see either the
//! old or the new complete file. Entries are not fsynced: an interrupted or killed run loses no
//! completed entry (the kernel holds it), and an entry torn by a power loss or an OS crash fails
//! its checksum on the next read and is recomputed — at the price of one simulation, where two
//! fsyncs per entry cost as much as the static screen of the design on a busy disk.
//!
//! **Reads** verify the format version, the key and the checksum. A corrupt, truncated or
//! mismatched entry is reported as [`Lookup::Corrupt`] with a warning, counted, and treated as a
//! miss; the caller recomputes and overwrites it. A corrupt entry is never trusted.

use std::fs::{self, File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use serde::{Deserialize, Serialize};

use crate::problem::{Outcome, Problem};

/// What an entry file holds.
#[derive(Clone, Copy)]
enum EntryKind {
    /// A design's evaluation outcome.
    Result,
    /// The static screen's rejection of a design (not a result: no objectives).
    ScreenVerdict,
}

/// Version of the entry format and of the key derivation; bump it to invalidate every entry.
/// 2: an outcome's failure is typed (`problem::Failure`) and each constraint carries its
/// reason.
pub const CACHE_FORMAT_VERSION: u32 = 2;

/// Environment variable naming the default cache directory.
pub const CACHE_DIR_ENV: &str = "OPTIMIZE_CACHE_DIR";

/// Directory used when neither an explicit directory nor [`CACHE_DIR_ENV`] is given.
pub const DEFAULT_CACHE_DIR: &str = ".optimize-cache";

/// Errors of the cache. Lookups never fail (a bad entry is a [`Lookup::Corrupt`]); opening and
/// writing can.
#[derive(Debug, thiserror::Error)]
pub enum CacheError {
    /// A file-system operation failed.
    #[error("cache I/O error on {path}: {source}")]
    Io {
        /// The path involved.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: io::Error,
    },
    /// A value could not be serialised.
    #[error("cannot serialise {what} for the cache: {message}")]
    Serialise {
        /// What was being serialised.
        what: &'static str,
        /// serde_json's message.
        message: String,
    },
}

fn io_err(path: &Path) -> impl FnOnce(io::Error) -> CacheError + '_ {
    move |source| CacheError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// A cache key: 64 lowercase hex digits.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct CacheKey(String);

impl CacheKey {
    /// The key of `design` under `problem`'s context.
    pub fn for_design<P: Problem>(problem: &P, design: &P::Design) -> Result<Self, CacheError> {
        let value = serde_json::to_value(design).map_err(|e| CacheError::Serialise {
            what: "design",
            message: e.to_string(),
        })?;
        Ok(Self::from_parts(
            &problem.context_key(),
            &canonical_json(&value),
        ))
    }

    /// The key of a design given as canonical JSON text under a context key.
    pub fn from_parts(context_key: &str, design_json: &str) -> Self {
        let mut h = blake3::Hasher::new();
        h.update(b"sprag-optimize/cache\0");
        h.update(&CACHE_FORMAT_VERSION.to_le_bytes());
        for part in [context_key, design_json] {
            h.update(&(part.len() as u64).to_le_bytes());
            h.update(part.as_bytes());
        }
        Self(h.finalize().to_hex().to_string())
    }

    /// The key as hex text.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl std::fmt::Display for CacheKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// Canonical JSON text of a value: object keys sorted, no whitespace, floats in serde_json's
/// shortest round-trip form.
pub fn canonical_json(value: &serde_json::Value) -> String {
    fn write(v: &serde_json::Value, out: &mut String) {
        use serde_json::Value;
        match v {
            Value::Object(map) => {
                let mut entries: Vec<_> = map.iter().collect();
                entries.sort_by(|a, b| a.0.cmp(b.0));
                out.push('{');
                for (i, (k, v)) in entries.into_iter().enumerate() {
                    if i > 0 {
                        out.push(',');
                    }
                    out.push_str(&Value::String(k.clone()).to_string());
                    out.push(':');
                    write(v, out);
                }
                out.push('}');
            }
            Value::Array(items) => {
                out.push('[');
                for (i, v) in items.iter().enumerate() {
                    if i > 0 {
                        out.push(',');
                    }
                    write(v, out);
                }
                out.push(']');
            }
            scalar => out.push_str(&scalar.to_string()),
        }
    }
    let mut out = String::new();
    write(value, &mut out);
    out
}

/// The result of a cache lookup.
#[derive(Clone, Debug, PartialEq)]
pub enum Lookup {
    /// A verified entry.
    Hit(Outcome),
    /// No entry.
    Miss,
    /// An entry exists but failed verification; treat as a miss and overwrite.
    Corrupt {
        /// What was wrong, naming the file.
        warning: String,
    },
}

/// The on-disk entry.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Entry {
    format_version: u32,
    key: String,
    checksum: String,
    payload: String,
}

#[derive(Debug, Default)]
struct Stats {
    hits: AtomicU64,
    misses: AtomicU64,
    corrupt: AtomicU64,
    writes: AtomicU64,
}

/// Snapshot of a cache's counters since it was opened.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct CacheStats {
    /// Verified entries returned.
    pub hits: u64,
    /// Lookups that found no entry.
    pub misses: u64,
    /// Entries that failed verification.
    pub corrupt: u64,
    /// Entries written.
    pub writes: u64,
}

/// A handle on a cache directory; cheap to clone (clones share counters).
#[derive(Clone, Debug)]
pub struct Cache {
    dir: PathBuf,
    stats: Arc<Stats>,
}

static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

impl Cache {
    /// Resolves the cache directory: `explicit` if given, else the environment variable
    /// [`CACHE_DIR_ENV`] if set and non-empty, else [`DEFAULT_CACHE_DIR`] in the current
    /// directory.
    pub fn resolve_dir(explicit: Option<&Path>) -> PathBuf {
        if let Some(dir) = explicit {
            return dir.to_path_buf();
        }
        match std::env::var_os(CACHE_DIR_ENV) {
            Some(v) if !v.is_empty() => PathBuf::from(v),
            _ => PathBuf::from(DEFAULT_CACHE_DIR),
        }
    }

    /// Opens (creating if needed) a cache in `dir`.
    pub fn open(dir: impl Into<PathBuf>) -> Result<Self, CacheError> {
        let dir = dir.into();
        fs::create_dir_all(&dir).map_err(io_err(&dir))?;
        let tag = dir.join("CACHEDIR.TAG");
        if !tag.exists() {
            // Best effort: the tag is a courtesy for backup tools, not needed for correctness.
            let _ = fs::write(
                &tag,
                "Signature: 8a477f597d28d172789f06886806bc55\n\
                 # Evaluation cache of sprag-optimize; safe to delete.\n",
            );
        }
        Ok(Self {
            dir,
            stats: Arc::new(Stats::default()),
        })
    }

    /// The cache directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Where the entry for `key` lives.
    pub fn entry_path(&self, key: &CacheKey) -> PathBuf {
        self.path_of(key, EntryKind::Result)
    }

    /// Where the screen verdict for `key` lives (beside the result entry, `<key>.verdict.json`).
    pub fn verdict_path(&self, key: &CacheKey) -> PathBuf {
        self.path_of(key, EntryKind::ScreenVerdict)
    }

    fn path_of(&self, key: &CacheKey, kind: EntryKind) -> PathBuf {
        let k = key.as_str();
        let suffix = match kind {
            EntryKind::Result => "json",
            EntryKind::ScreenVerdict => "verdict.json",
        };
        self.dir
            .join(&k[..2.min(k.len())])
            .join(format!("{k}.{suffix}"))
    }

    /// Counters since the cache was opened (shared by clones).
    pub fn stats(&self) -> CacheStats {
        CacheStats {
            hits: self.stats.hits.load(Ordering::Relaxed),
            misses: self.stats.misses.load(Ordering::Relaxed),
            corrupt: self.stats.corrupt.load(Ordering::Relaxed),
            writes: self.stats.writes.load(Ordering::Relaxed),
        }
    }

    /// Whether an entry for `key` exists, without reading or verifying it (and without
    /// counting a lookup): a cheap test for "this design was simulated before".
    pub fn has_entry(&self, key: &CacheKey) -> bool {
        self.entry_path(key).is_file()
    }

    /// Looks `key` up, verifying the entry.
    pub fn get(&self, key: &CacheKey) -> Lookup {
        let result = self.read(key, EntryKind::Result);
        let counter = match result {
            Lookup::Hit(_) => &self.stats.hits,
            Lookup::Miss => &self.stats.misses,
            Lookup::Corrupt { .. } => &self.stats.corrupt,
        };
        counter.fetch_add(1, Ordering::Relaxed);
        result
    }

    /// Looks up the screen's verdict (a rejection) on `key`'s design, verifying the entry; not
    /// counted in [`Cache::stats`], which count results.
    pub fn get_verdict(&self, key: &CacheKey) -> Lookup {
        self.read(key, EntryKind::ScreenVerdict)
    }

    fn read(&self, key: &CacheKey, kind: EntryKind) -> Lookup {
        let path = self.path_of(key, kind);
        match fs::read(&path) {
            Err(e) if e.kind() == io::ErrorKind::NotFound => Lookup::Miss,
            Err(e) => Lookup::Corrupt {
                warning: format!("cache entry {} unreadable: {e}", path.display()),
            },
            Ok(bytes) => match verify(&bytes, key) {
                Ok(outcome) => Lookup::Hit(outcome),
                Err(why) => Lookup::Corrupt {
                    warning: format!(
                        "cache entry {} is corrupt ({why}); recomputing",
                        path.display()
                    ),
                },
            },
        }
    }

    /// Stores `outcome` under `key` atomically (temp file, rename; module docs) under the shard
    /// lock.
    pub fn put(&self, key: &CacheKey, outcome: &Outcome) -> Result<(), CacheError> {
        self.write(key, outcome, EntryKind::Result)?;
        self.stats.writes.fetch_add(1, Ordering::Relaxed);
        Ok(())
    }

    /// Stores the screen's rejection of `key`'s design (as [`Cache::put`]; not counted in
    /// [`Cache::stats`]).
    pub fn put_verdict(&self, key: &CacheKey, outcome: &Outcome) -> Result<(), CacheError> {
        self.write(key, outcome, EntryKind::ScreenVerdict)
    }

    fn write(&self, key: &CacheKey, outcome: &Outcome, kind: EntryKind) -> Result<(), CacheError> {
        let payload = serde_json::to_string(outcome).map_err(|e| CacheError::Serialise {
            what: "outcome",
            message: e.to_string(),
        })?;
        let entry = Entry {
            format_version: CACHE_FORMAT_VERSION,
            key: key.as_str().to_owned(),
            checksum: blake3::hash(payload.as_bytes()).to_hex().to_string(),
            payload,
        };
        let text = serde_json::to_string(&entry).map_err(|e| CacheError::Serialise {
            what: "cache entry",
            message: e.to_string(),
        })?;

        let path = self.path_of(key, kind);
        let shard = path.parent().unwrap_or(&self.dir).to_path_buf();
        fs::create_dir_all(&shard).map_err(io_err(&shard))?;
        let lock_path = shard.join(".lock");
        let lock = OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lock_path)
            .map_err(io_err(&lock_path))?;
        lock.lock().map_err(io_err(&lock_path))?;

        let tmp = shard.join(format!(
            ".{}.{}.{}.tmp",
            key.as_str(),
            std::process::id(),
            TEMP_COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        let written = (|| -> io::Result<()> {
            // No fsync (module docs, "Writes"): the checksum catches what a power loss tears.
            let mut f = File::create(&tmp)?;
            f.write_all(text.as_bytes())?;
            drop(f);
            fs::rename(&tmp, &path)?;
            Ok(())
        })();
        if written.is_err() {
            let _ = fs::remove_file(&tmp);
        }
        // Unlocking also happens when `lock` is dropped; an explicit unlock error is harmless.
        let _ = lock.unlock();
        written.map_err(io_err(&path))
    }
}

fn verify(bytes: &[u8], key: &CacheKey) -> Result<Outcome, String> {
    let text = std::str::from_utf8(bytes).map_err(|_| "not UTF-8".to_owned())?;
    let entry: Entry = serde_json::from_str(text).map_err(|e| format!("unparsable: {e}"))?;
    if entry.format_version != CACHE_FORMAT_VERSION {
        return Err(format!(
            "format version {} instead of {CACHE_FORMAT_VERSION}",
            entry.format_version
        ));
    }
    if entry.key != key.as_str() {
        return Err(format!("holds key {} instead", entry.key));
    }
    let checksum = blake3::hash(entry.payload.as_bytes()).to_hex().to_string();
    if checksum != entry.checksum {
        return Err("checksum mismatch".to_owned());
    }
    serde_json::from_str(&entry.payload).map_err(|e| format!("payload unparsable: {e}"))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::problem::ConstraintMargin;

    /// A fresh empty directory for one test (the `tempfile` crate, as every unit test of the
    /// workspace; kept after the test so a failure can be inspected).
    pub(crate) fn temp_dir(name: &str) -> PathBuf {
        tempfile::Builder::new()
            .prefix(&format!("search-test-{name}-"))
            .tempdir()
            .unwrap()
            .keep()
    }

    fn outcome(x: f64) -> Outcome {
        Outcome::new(
            vec![x, 1.0 / 3.0, 1e-310],
            vec![ConstraintMargin::new("a", x - 0.5)],
        )
        .with_metric("long_count", 6.0)
    }

    #[test]
    fn round_trip_is_bit_identical() {
        let cache = Cache::open(temp_dir("rt")).unwrap();
        let key = CacheKey::from_parts("ctx", "{\"x\":1}");
        assert_eq!(cache.get(&key), Lookup::Miss);
        let o = outcome(0.1 + 0.2);
        cache.put(&key, &o).unwrap();
        match cache.get(&key) {
            Lookup::Hit(back) => {
                assert_eq!(back, o);
                let a = back.objectives.unwrap();
                let b = o.objectives.unwrap();
                assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(
            cache.stats(),
            CacheStats {
                hits: 1,
                misses: 1,
                corrupt: 0,
                writes: 1
            }
        );
        assert!(cache.entry_path(&key).starts_with(cache.dir()));
    }

    #[test]
    fn key_depends_on_context_and_design_not_field_order() {
        let a = serde_json::json!({"b": 1, "a": [1.5, {"z": 1, "y": 2}]});
        let b: serde_json::Value =
            serde_json::from_str(r#"{"a":[1.5,{"y":2,"z":1}],"b":1}"#).unwrap();
        assert_eq!(canonical_json(&a), canonical_json(&b));
        let k1 = CacheKey::from_parts("ctx1", &canonical_json(&a));
        assert_eq!(k1, CacheKey::from_parts("ctx1", &canonical_json(&b)));
        assert_ne!(k1, CacheKey::from_parts("ctx2", &canonical_json(&a)));
        assert_ne!(k1, CacheKey::from_parts("ctx1", "{}"));
        // Length prefixes: moving text between the parts changes the key.
        assert_ne!(
            CacheKey::from_parts("ab", "c"),
            CacheKey::from_parts("a", "bc")
        );
        assert_eq!(k1.as_str().len(), 64);
    }

    #[test]
    fn corrupt_entries_are_detected() {
        let cache = Cache::open(temp_dir("corrupt")).unwrap();
        let key = CacheKey::from_parts("ctx", "d");
        let o = outcome(0.7);
        let path = cache.entry_path(&key);

        // Flip one byte in the payload (inside a digit, so the JSON stays parsable).
        cache.put(&key, &o).unwrap();
        let mut bytes = fs::read(&path).unwrap();
        let pos = bytes
            .windows(3)
            .position(|w| w == b"0.7")
            .expect("payload digit");
        bytes[pos + 2] = b'8';
        fs::write(&path, &bytes).unwrap();
        match cache.get(&key) {
            Lookup::Corrupt { warning } => assert!(warning.contains("checksum"), "{warning}"),
            other => panic!("{other:?}"),
        }

        // Truncate.
        cache.put(&key, &o).unwrap();
        let bytes = fs::read(&path).unwrap();
        fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
        assert!(matches!(cache.get(&key), Lookup::Corrupt { .. }));

        // Empty file.
        fs::write(&path, b"").unwrap();
        assert!(matches!(cache.get(&key), Lookup::Corrupt { .. }));

        // An entry copied under another key's name.
        let other = CacheKey::from_parts("ctx", "other");
        cache.put(&other, &o).unwrap();
        fs::copy(cache.entry_path(&other), &path).unwrap();
        match cache.get(&key) {
            Lookup::Corrupt { warning } => assert!(warning.contains("key"), "{warning}"),
            other => panic!("{other:?}"),
        }

        // Wrong format version.
        let text = fs::read_to_string(cache.entry_path(&other)).unwrap();
        fs::write(
            cache.entry_path(&other),
            text.replace(
                &format!("\"format_version\":{CACHE_FORMAT_VERSION}"),
                "\"format_version\":99",
            ),
        )
        .unwrap();
        assert!(matches!(cache.get(&other), Lookup::Corrupt { .. }));

        // Overwriting repairs.
        cache.put(&key, &o).unwrap();
        assert_eq!(cache.get(&key), Lookup::Hit(o));
        assert_eq!(cache.stats().corrupt, 5);
    }

    #[test]
    fn resolve_dir_prefers_explicit() {
        let explicit = Path::new("/tmp/x");
        assert_eq!(Cache::resolve_dir(Some(explicit)), explicit);
        // Without an explicit dir the result is the env var or the default; both are relative
        // to nothing we control here, so only check it is not empty.
        assert!(!Cache::resolve_dir(None).as_os_str().is_empty());
    }

    fn hammer(cache: &Cache, writer: u64, rounds: u64) {
        for r in 0..rounds {
            for k in 0..8u64 {
                let key = CacheKey::from_parts("ctx", &format!("shared-{k}"));
                // Every writer writes a different (but valid) outcome under the same keys.
                cache
                    .put(&key, &outcome((writer * 1000 + r) as f64))
                    .unwrap();
                match cache.get(&key) {
                    Lookup::Hit(_) => {}
                    other => panic!("unreadable entry during concurrent writes: {other:?}"),
                }
            }
        }
    }

    #[test]
    fn concurrent_threads_never_leave_unreadable_entries() {
        let cache = Cache::open(temp_dir("threads")).unwrap();
        std::thread::scope(|s| {
            for w in 0..4 {
                let c = cache.clone();
                s.spawn(move || hammer(&c, w, 25));
            }
        });
        for k in 0..8u64 {
            let key = CacheKey::from_parts("ctx", &format!("shared-{k}"));
            assert!(matches!(cache.get(&key), Lookup::Hit(_)));
        }
        assert_eq!(cache.stats().corrupt, 0);
    }

    /// Marker the child writer leaves once it has hammered the cache: the parent's proof that
    /// a second process really wrote (a filter that matched no test would also exit 0).
    const CHILD_DONE: &str = "child-writer-done";

    /// Child side of [`two_processes_sharing_a_cache`], which re-executes this test binary to
    /// run it; ignored in a normal run, and a failure when run without the parent's folder.
    #[test]
    #[ignore = "the child process of two_processes_sharing_a_cache, which starts it"]
    fn child_process_writer() {
        let dir = std::env::var_os("OPTIMIZER_CACHE_CHILD_DIR")
            .map(PathBuf::from)
            .expect(
                "started by two_processes_sharing_a_cache, which sets OPTIMIZER_CACHE_CHILD_DIR",
            );
        let cache = Cache::open(&dir).unwrap();
        hammer(&cache, 7, 40);
        fs::write(dir.join(CHILD_DONE), b"").unwrap();
    }

    #[test]
    fn two_processes_sharing_a_cache() {
        let dir = temp_dir("procs");
        let exe = std::env::current_exe().unwrap();
        let child = std::process::Command::new(exe)
            .args([
                "--exact",
                "cache::tests::child_process_writer",
                "--ignored",
                "--test-threads=1",
            ])
            .env("OPTIMIZER_CACHE_CHILD_DIR", &dir)
            .stdout(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let cache = Cache::open(&dir).unwrap();
        hammer(&cache, 1, 40);
        let status = child.wait_with_output().unwrap().status;
        assert!(status.success(), "child writer failed");
        assert!(
            dir.join(CHILD_DONE).is_file(),
            "the child process ran no writer (test filter out of date?)"
        );
        for k in 0..8u64 {
            let key = CacheKey::from_parts("ctx", &format!("shared-{k}"));
            assert!(matches!(cache.get(&key), Lookup::Hit(_)));
        }
        // No temp files are left behind.
        for shard in fs::read_dir(&dir).unwrap() {
            let shard = shard.unwrap().path();
            if shard.is_dir() {
                for f in fs::read_dir(&shard).unwrap() {
                    let name = f.unwrap().file_name();
                    assert!(!name.to_string_lossy().ends_with(".tmp"), "{name:?}");
                }
            }
        }
    }
}
