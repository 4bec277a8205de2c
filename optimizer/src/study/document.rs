//! Reading a study: the bytes of each file (a regular file only), TOML syntax (the first
//! error, placed with [`super::syntax`]), `study.include` files
//! merged into one document with the file and line of every key, and the problems found on
//! the way ([`Problem`], [`StudyError`]). The merged document is then checked section by
//! section ([`super::build`]).

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::io::Read;
use std::path::{Path, PathBuf};

use toml::de::{DeTable, DeValue};

use super::reader::join;
use super::syntax;
use super::{MAX_FILE_BYTES, Study};

#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct Problem {
    /// File the problem is in.
    pub file: PathBuf,
    /// 1-based line (0 when the problem has no place, e.g. a missing section).
    pub line: usize,
    /// Dotted key path (`clutch.sprag_count`), or empty for file-level problems.
    pub key: String,
    /// What is wrong, in words.
    pub message: String,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let file = self.file.display();
        match (self.line, self.key.is_empty()) {
            (0, true) => write!(f, "{file}: {}", self.message),
            (0, false) => write!(f, "{file}: key `{}`: {}", self.key, self.message),
            (l, true) => write!(f, "{file}:{l}: {}", self.message),
            (l, false) => write!(f, "{file}:{l}: key `{}`: {}", self.key, self.message),
        }
    }
}

/// Every problem found in a study (never only the first).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct StudyError {
    /// The problems, sorted by file and line.
    pub problems: Vec<Problem>,
}

impl fmt::Display for StudyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let n = self.problems.len();
        writeln!(
            f,
            "{n} problem{} in the study:",
            if n == 1 { "" } else { "s" }
        )?;
        for p in &self.problems {
            writeln!(f, "  {p}")?;
        }
        Ok(())
    }
}

/// A parsed document: the value tree plus the file and line of every key.
pub(super) struct Document {
    /// The merged value tree.
    pub(super) table: toml::Table,
    /// Dotted key path → (file, line).
    pub(super) lines: BTreeMap<String, (PathBuf, usize)>,
    /// The text does not end with a newline (a hint that the file was cut short).
    unterminated: Option<usize>,
}

impl Document {
    fn line_of(&self, key: &str) -> usize {
        self.lines.get(key).map(|(_, l)| *l).unwrap_or(0)
    }
}

/// Collects every problem of one study (and of its includes) while it is read and checked.
#[derive(Default)]
pub(super) struct Loader {
    problems: Vec<Problem>,
}

pub(super) fn line_starts(text: &str) -> Vec<usize> {
    std::iter::once(0)
        .chain(text.match_indices('\n').map(|(i, _)| i + 1))
        .collect()
}

pub(super) fn line_at(starts: &[usize], offset: usize) -> usize {
    match starts.binary_search(&offset) {
        Ok(i) => i + 1,
        Err(i) => i.max(1),
    }
}

fn record_lines(
    file: &Path,
    starts: &[usize],
    prefix: &str,
    table: &DeTable<'_>,
    out: &mut BTreeMap<String, (PathBuf, usize)>,
) {
    for (k, v) in table.iter() {
        let path = join(prefix, k.get_ref());
        out.insert(
            path.clone(),
            (file.to_path_buf(), line_at(starts, k.span().start)),
        );
        match v.get_ref() {
            DeValue::Table(t) => record_lines(file, starts, &path, t, out),
            DeValue::Array(a) => {
                for (i, item) in a.iter().enumerate() {
                    if let DeValue::Table(t) = item.get_ref() {
                        let ipath = format!("{path}[{i}]");
                        out.insert(
                            ipath.clone(),
                            (file.to_path_buf(), line_at(starts, item.span().start)),
                        );
                        record_lines(file, starts, &ipath, t, out);
                    }
                }
            }
            _ => {}
        }
    }
}

/// A number for messages: at most 10 significant digits, no representation noise
impl Loader {
    /// Records a problem.
    pub(super) fn push(&mut self, file: &Path, line: usize, key: &str, message: impl Into<String>) {
        self.problems.push(Problem {
            file: file.to_path_buf(),
            line,
            key: key.to_string(),
            message: message.into(),
        });
    }

    /// Every problem recorded, sorted and deduplicated (never none).
    pub(super) fn into_error(mut self) -> StudyError {
        self.problems.sort();
        self.problems.dedup();
        if self.problems.is_empty() {
            // Never an error without a reason.
            self.problems.push(Problem {
                file: PathBuf::new(),
                line: 0,
                key: String::new(),
                message: "the study is invalid".to_string(),
            });
        }
        StudyError {
            problems: self.problems,
        }
    }

    /// Reads at most [`MAX_FILE_BYTES`] of a file, which must be a regular file: a FIFO or
    /// `/dev/stdin` on a pipe would block, a device such as `/dev/zero` never ends.
    pub(super) fn read_file(&mut self, path: &Path, include: bool) -> Option<Vec<u8>> {
        let what = if include { "included file" } else { "file" };
        match std::fs::metadata(path) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                self.push(path, 0, "", format!("the {what} does not exist"));
                return None;
            }
            Err(e) => {
                self.push(path, 0, "", format!("cannot read the {what}: {e}"));
                return None;
            }
            Ok(m) if m.is_dir() => {
                self.push(
                    path,
                    0,
                    "",
                    format!("the {what} is a directory, not a regular file"),
                );
                return None;
            }
            Ok(m) if include && !m.is_file() => {
                self.push(path, 0, "", "an included file must be a regular file");
                return None;
            }
            // Opening a FIFO blocks until a writer appears and a device such as /dev/zero
            // never ends: refuse anything but a regular file before opening it.
            Ok(m) if !m.is_file() => {
                self.push(
                    path,
                    0,
                    "",
                    format!("the {what} is not a regular file (a FIFO, a device or a socket), not a TOML study"),
                );
                return None;
            }
            Ok(m) if m.is_file() && m.len() > MAX_FILE_BYTES => {
                self.push(path, 0, "", too_large(m.len()));
                return None;
            }
            Ok(_) => {}
        }
        let mut bytes = Vec::new();
        let read = std::fs::File::open(path)
            .and_then(|f| f.take(MAX_FILE_BYTES + 1).read_to_end(&mut bytes));
        match read {
            Err(e) => {
                self.push(path, 0, "", format!("cannot read the {what}: {e}"));
                None
            }
            Ok(n) if n as u64 > MAX_FILE_BYTES => {
                self.push(path, 0, "", too_large(n as u64));
                None
            }
            Ok(_) => Some(bytes),
        }
    }

    /// The bytes as TOML text, or a problem saying why they are not.
    fn decode<'b>(&mut self, bytes: &'b [u8], path: &Path, include: bool) -> Option<&'b str> {
        let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
        // An included parameter file may be empty; a study may not.
        if !include && bytes.iter().all(|b| b.is_ascii_whitespace()) {
            self.push(
                path,
                0,
                "",
                "the file is empty: a study needs at least [study], [clutch], [space], [constraints], [objectives], [search] and [rule]",
            );
            return None;
        }
        if bytes.starts_with(b"\xFF\xFE") || bytes.starts_with(b"\xFE\xFF") {
            self.push(
                path,
                0,
                "",
                "the file is UTF-16 text: save it as UTF-8 (TOML files are UTF-8)",
            );
            return None;
        }
        if let Some(at) = bytes.iter().position(|&b| b == 0) {
            let line = 1 + bytes[..at].iter().filter(|&&b| b == b'\n').count();
            self.push(
                path,
                line,
                "",
                "the file is binary (contains NUL bytes), not a TOML study",
            );
            return None;
        }
        match std::str::from_utf8(bytes) {
            Ok(t) => Some(t),
            Err(e) => {
                let at = e.valid_up_to();
                let line = 1 + bytes[..at].iter().filter(|&&b| b == b'\n').count();
                let byte = bytes.get(at).copied().unwrap_or(0);
                self.push(
                    path,
                    line,
                    "",
                    format!(
                        "the file is not UTF-8 text (invalid byte 0x{byte:02X} at offset {at}), not a TOML study"
                    ),
                );
                None
            }
        }
    }

    /// Parses TOML text, reporting every syntax error.
    fn parse(&mut self, text: &str, path: &Path) -> Option<Document> {
        let starts = line_starts(text);
        let last_line = starts.len();
        let unterminated = (!text.is_empty() && !text.ends_with('\n')).then_some(last_line);
        let (de, errors) = DeTable::parse_recoverable(text);
        if !errors.is_empty() {
            self.syntax_error(text, &starts, path, &errors, unterminated);
            return None;
        }
        let mut lines = BTreeMap::new();
        record_lines(path, &starts, "", de.get_ref(), &mut lines);
        let table: toml::Table = match toml::from_str(text) {
            Ok(t) => t,
            Err(e) => {
                // Values the syntax accepts but a 64-bit number cannot hold (`1e400`, an
                // integer beyond i64) fail here: name the key that holds them.
                let at = e.span().map(|s| s.start);
                let line = at.map(|a| line_at(&starts, a)).unwrap_or(0);
                let key = at
                    .and_then(|a| syntax::value_key_at(de.get_ref(), "", a))
                    .unwrap_or_default();
                let value = e.span().and_then(|s| text.get(s)).map(str::trim);
                let raw = e.message().trim();
                let message = match value {
                    // The deserialiser calls a too large integer "invalid type … as i128".
                    Some(v) if raw.contains("i128") => {
                        format!("number out of range: `{v}` does not fit a 64-bit integer")
                    }
                    Some(v) if raw.contains("overflow") => {
                        format!("number out of range: `{v}` does not fit a 64-bit float ({raw})")
                    }
                    Some(v) => format!("TOML error: {raw} (`{v}`)"),
                    None => format!("TOML error: {raw}"),
                };
                self.push(path, line, &key, message);
                return None;
            }
        };
        Some(Document {
            table,
            lines,
            unterminated,
        })
    }

    /// Records the first of the parser's `errors` (by position) as the one syntax problem.
    fn syntax_error(
        &mut self,
        text: &str,
        starts: &[usize],
        path: &Path,
        errors: &[toml::de::Error],
        unterminated: Option<usize>,
    ) {
        // Only the first syntax error is reported: after an unclosed bracket the parser's
        // recovery reads every later line as part of the open value and complains about each,
        // which buries the one real mistake.
        let Some(first) = errors
            .iter()
            .min_by_key(|e| e.span().map(|s| s.start).unwrap_or(usize::MAX))
        else {
            return;
        };
        let span = first.span();
        let line = span.as_ref().map(|s| line_at(starts, s.start)).unwrap_or(0);
        let mut message = first.message().trim().to_string();
        if message == "duplicate key"
            && let Some(name) = span.as_ref().and_then(|s| text.get(s.clone()))
        {
            message = format!("duplicate key `{}`", name.trim());
        }
        let mut hints = Vec::new();
        // After an unclosed bracket the parser fails on a later line; the key is the one
        // whose value the bracket opened.
        let mut key_line = line;
        if let Some(s) = &span
            && let Some((bracket, opened)) = syntax::unclosed_before(text, starts, s.start)
            && opened < line
        {
            hints.push(format!(
                "the `{bracket}` opened on line {opened} is never closed"
            ));
            key_line = opened;
        }
        let key = syntax::key_at_line(text, key_line).unwrap_or_default();
        if unterminated == Some(line) {
            hints.push("the file ends here without a newline: is it truncated?".to_string());
        }
        let hint = if hints.is_empty() {
            String::new()
        } else {
            format!(" ({})", hints.join("; "))
        };
        let more = if errors.len() > 1 {
            "; parsing stops at the first syntax error"
        } else {
            ""
        };
        self.push(
            path,
            line,
            &key,
            format!("TOML syntax error: {message}{hint}{more}"),
        );
    }

    /// Decodes, parses, merges the includes and checks every section.
    pub(super) fn load_bytes(mut self, bytes: &[u8], path: &Path) -> Result<Study, StudyError> {
        let Some(text) = self.decode(bytes, path, false) else {
            return Err(self.into_error());
        };
        let Some(mut doc) = self.parse(text, path) else {
            return Err(self.into_error());
        };
        if doc.table.is_empty() {
            self.push(
                path,
                0,
                "",
                "the file holds no keys (only comments or blank lines): a study needs at least [study], [clutch], [space], [constraints], [objectives], [search] and [rule]",
            );
            return Err(self.into_error());
        }
        let includes = self.includes(path, &mut doc);
        let study = self.build(path, &doc, includes);
        match study {
            Some(s) if self.problems.is_empty() => Ok(s),
            _ => {
                if let Some(line) = doc.unterminated {
                    self.push(
                        path,
                        line,
                        "",
                        "the file does not end with a newline: it may be truncated (cut short)",
                    );
                }
                Err(self.into_error())
            }
        }
    }

    /// Resolves and merges `study.include` files; returns the resolved paths.
    fn includes(&mut self, path: &Path, doc: &mut Document) -> Vec<PathBuf> {
        let key = "study.include";
        let Some(list) = doc
            .table
            .get("study")
            .and_then(|s| s.as_table())
            .and_then(|s| s.get("include"))
            .cloned()
        else {
            return Vec::new();
        };
        let line = doc.line_of(key);
        let file = doc
            .lines
            .get(key)
            .map(|(f, _)| f.clone())
            .unwrap_or_else(|| path.to_path_buf());
        let names: Vec<String> = match list {
            toml::Value::String(s) => vec![s],
            toml::Value::Array(a) => {
                let mut names = Vec::new();
                for v in a {
                    match v {
                        toml::Value::String(s) => names.push(s),
                        other => self.push(
                            &file,
                            line,
                            key,
                            format!("must hold file paths (strings), found {}", other.type_str()),
                        ),
                    }
                }
                names
            }
            other => {
                self.push(
                    &file,
                    line,
                    key,
                    format!(
                        "must be a file path or an array of file paths, got {}",
                        other.type_str()
                    ),
                );
                Vec::new()
            }
        };
        let base = path.parent().unwrap_or(Path::new("."));
        let me = std::fs::canonicalize(path).ok();
        let mut seen = BTreeSet::new();
        let mut includes = Vec::new();
        for name in names {
            if name.trim().is_empty() {
                self.push(&file, line, key, "an include path is empty");
                continue;
            }
            if name.contains('\0') {
                self.push(&file, line, key, "an include path contains a NUL character");
                continue;
            }
            let inc_path = base.join(&name);
            let canonical = std::fs::canonicalize(&inc_path).ok();
            if canonical.is_some() && canonical == me {
                self.push(
                    &file,
                    line,
                    key,
                    format!("`{name}` includes the study itself"),
                );
                continue;
            }
            if !seen.insert(canonical.clone().unwrap_or_else(|| inc_path.clone())) {
                self.push(&file, line, key, format!("`{name}` is included twice"));
                continue;
            }
            includes.push(inc_path.clone());
            // Problems reading an include are reported at the include key of the study.
            let mut sub = Loader::default();
            let inc = sub.read_file(&inc_path, true).and_then(|bytes| {
                let text = sub.decode(&bytes, &inc_path, true)?.to_string();
                sub.parse(&text, &inc_path)
            });
            for p in sub.problems {
                let where_ = if p.line > 0 {
                    format!("{}:{}", inc_path.display(), p.line)
                } else {
                    inc_path.display().to_string()
                };
                let message = if p.message.contains("does not exist") {
                    format!(
                        "included file `{name}` does not exist (looked for {})",
                        inc_path.display()
                    )
                } else {
                    let key = if p.key.is_empty() {
                        String::new()
                    } else {
                        format!("key `{}`: ", p.key)
                    };
                    format!("included file `{name}` ({where_}): {key}{}", p.message)
                };
                self.push(&file, line, key, message);
            }
            if let Some(inc) = inc {
                self.merge(doc, inc);
            }
        }
        includes
    }

    /// Merges an included document into the study document; a key present in both is an error.
    fn merge(&mut self, into: &mut Document, inc: Document) {
        fn walk(
            loader: &mut Loader,
            into: &mut toml::Table,
            from: toml::Table,
            prefix: &str,
            lines_into: &BTreeMap<String, (PathBuf, usize)>,
            lines_from: &BTreeMap<String, (PathBuf, usize)>,
        ) {
            for (k, v) in from {
                let path = join(prefix, &k);
                match (into.get_mut(&k), v) {
                    (Some(toml::Value::Table(a)), toml::Value::Table(b)) => {
                        walk(loader, a, b, &path, lines_into, lines_from)
                    }
                    (Some(_), _) => {
                        let (f, l) = lines_from.get(&path).cloned().unwrap_or_default();
                        let (f0, l0) = lines_into.get(&path).cloned().unwrap_or_default();
                        loader.push(
                            &f,
                            l,
                            &path,
                            format!(
                                "set both here and in {}:{l0}; a key may be set in one place only",
                                f0.display()
                            ),
                        );
                    }
                    (None, v) => {
                        into.insert(k, v);
                    }
                }
            }
        }
        let lines_into = into.lines.clone();
        walk(
            self,
            &mut into.table,
            inc.table,
            "",
            &lines_into,
            &inc.lines,
        );
        for (k, v) in inc.lines {
            into.lines.entry(k).or_insert(v);
        }
    }
}

fn too_large(len: u64) -> String {
    format!(
        "the file is too large to be a study ({len} bytes or more; the limit is {MAX_FILE_BYTES})"
    )
}
