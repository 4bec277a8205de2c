//! Placing a TOML syntax error for a reader: the key written on an error's line, the bracket
//! left open before it, and the key whose value holds an offset. The parser reports where
//! parsing failed, which after an unclosed `[` is a later line; these helpers name the line
//! and the key where the mistake was made.

use toml::de::{DeTable, DeValue};

use super::reader::join;

/// The lexical state of the scan in [`unclosed_before`].
#[derive(Clone, Copy, PartialEq, Eq)]
enum Lex {
    Normal,
    Comment,
    Basic,
    Literal,
    MultiBasic,
    MultiLiteral,
}

/// The outermost `[` or `{` still open at byte `offset` of `text` (outside strings and
/// comments), with its 1-based line.
pub(super) fn unclosed_before(
    text: &str,
    starts: &[usize],
    offset: usize,
) -> Option<(char, usize)> {
    let bytes = text.as_bytes();
    let end = offset.min(bytes.len());
    let mut stack: Vec<(char, usize)> = Vec::new();
    let mut state = Lex::Normal;
    let mut i = 0;
    while i < end {
        let b = bytes[i];
        let rest = &bytes[i..];
        match state {
            Lex::Normal => match b {
                b'#' => state = Lex::Comment,
                b'"' if rest.starts_with(b"\"\"\"") => {
                    state = Lex::MultiBasic;
                    i += 2;
                }
                b'"' => state = Lex::Basic,
                b'\'' if rest.starts_with(b"'''") => {
                    state = Lex::MultiLiteral;
                    i += 2;
                }
                b'\'' => state = Lex::Literal,
                b'[' | b'{' => stack.push((b as char, super::document::line_at(starts, i))),
                b']' | b'}' => {
                    let open = if b == b']' { '[' } else { '{' };
                    if stack.last().is_some_and(|(c, _)| *c == open) {
                        stack.pop();
                    }
                }
                _ => {}
            },
            Lex::Comment => {
                if b == b'\n' {
                    state = Lex::Normal;
                }
            }
            // A one-line string ends at its quote, or (malformed) at the end of its line.
            Lex::Basic => match b {
                b'\\' => i += 1,
                b'"' | b'\n' => state = Lex::Normal,
                _ => {}
            },
            Lex::Literal => {
                if b == b'\'' || b == b'\n' {
                    state = Lex::Normal;
                }
            }
            Lex::MultiBasic => match b {
                b'\\' => i += 1,
                b'"' if rest.starts_with(b"\"\"\"") => {
                    state = Lex::Normal;
                    i += 2;
                }
                _ => {}
            },
            Lex::MultiLiteral => {
                if rest.starts_with(b"'''") {
                    state = Lex::Normal;
                    i += 2;
                }
            }
        }
        i += 1;
    }
    stack.first().copied()
}

/// A key as written (`a . "b"` → `a.b`).
fn clean_key(raw: &str) -> Option<String> {
    let parts: Vec<&str> = raw
        .split('.')
        .map(|p| p.trim().trim_matches('"').trim_matches('\''))
        .collect();
    let ok = parts.iter().all(|p| {
        !p.is_empty()
            && p.chars()
                .all(|c| c.is_alphanumeric() || matches!(c, '_' | '-' | ' '))
    });
    ok.then(|| parts.join("."))
}

/// The dotted key written on 1-based `line` of `text` (`key = …` under the last table header
/// above it, `name[i]` for the i-th `[[name]]`), or the table named by a header on that line.
pub(super) fn key_at_line(text: &str, line: usize) -> Option<String> {
    let lines: Vec<&str> = text.split('\n').collect();
    let this = lines.get(line.checked_sub(1)?)?.trim();
    if this.starts_with('[') {
        let name = this.trim_start_matches('[');
        return clean_key(name.split(']').next()?);
    }
    let (key, _) = this.split_once('=')?;
    let key = clean_key(key)?;
    let mut section = String::new();
    let mut counts: std::collections::BTreeMap<String, usize> = Default::default();
    for l in lines.iter().take(line - 1) {
        let l = l.trim();
        if let Some(name) = l.strip_prefix("[[") {
            if let Some(name) = name.split("]]").next().and_then(clean_key) {
                let n = counts.entry(name.clone()).or_insert(0);
                section = format!("{name}[{n}]");
                *n += 1;
            }
        } else if let Some(name) = l.strip_prefix('[')
            && let Some(name) = name.split(']').next().and_then(clean_key)
        {
            section = name;
        }
    }
    Some(join(&section, &key))
}

/// The dotted key (as recorded for line numbers: `name[i]` for array tables) whose value spans
/// byte `offset`, looking inside every table.
pub(super) fn value_key_at(table: &DeTable<'_>, prefix: &str, offset: usize) -> Option<String> {
    for (k, v) in table.iter() {
        let path = join(prefix, k.get_ref());
        let inside = v.span().contains(&offset);
        match v.get_ref() {
            DeValue::Table(t) => {
                if let Some(found) = value_key_at(t, &path, offset) {
                    return Some(found);
                }
                if inside {
                    return Some(path);
                }
            }
            DeValue::Array(a) => {
                for (i, item) in a.iter().enumerate() {
                    if let DeValue::Table(t) = item.get_ref()
                        && let Some(found) = value_key_at(t, &format!("{path}[{i}]"), offset)
                    {
                        return Some(found);
                    }
                }
                if inside {
                    return Some(path);
                }
            }
            _ if inside => return Some(path),
            _ => {}
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::document::line_starts;

    #[test]
    fn study_unclosed_bracket_is_found_outside_strings_and_comments() {
        let text = "a = 1\n# [ not this\ns = \"[ nor this\"\nb = [1, 2,\n  3\nc = 4\n";
        let starts = line_starts(text);
        let at = text.find("c = 4").unwrap();
        assert_eq!(unclosed_before(text, &starts, at), Some(('[', 4)));
        let closed = "[t]\nb = [1, { x = 2 }]\nc = 4\n";
        let starts = line_starts(closed);
        assert_eq!(unclosed_before(closed, &starts, closed.len()), None);
    }

    #[test]
    fn study_key_at_line_names_the_section() {
        let text =
            "[clutch]\nsectors = 3\n[[sprag_type]]\nname = \"A\"\n[[sprag_type]]\nname = \"B\"\n";
        assert_eq!(key_at_line(text, 2).as_deref(), Some("clutch.sectors"));
        assert_eq!(key_at_line(text, 6).as_deref(), Some("sprag_type[1].name"));
        assert_eq!(key_at_line(text, 1).as_deref(), Some("clutch"));
        assert_eq!(key_at_line(text, 99), None);
    }
}
