//! A small document model (sections, paragraphs, lists, tables, figures, notices) with two
//! renderers: GitHub-flavoured Markdown and self-contained HTML.
//!
//! The report's content is built once as a [`Document`] (see [`crate::content`]) and
//! rendered twice, so `report.md` and `report.html` cannot drift apart. The HTML inlines
//! every SVG, carries its own CSS, and needs no script, network or external file; the
//! Markdown links the same plots by relative path (`plots/<name>.svg`). A [`Block::Verdict`]
//! is rendered first, right under the title and above the contents, wherever it stands in
//! the document.

use std::fmt::Write as _;

/// A run of inline text.
#[derive(Debug, Clone, PartialEq)]
pub enum Span {
    /// Plain text.
    Text(String),
    /// An identifier, file name or formula, set in monospace.
    Code(String),
    /// Emphasised text.
    Strong(String),
    /// A link to an element of the same document: (text, element id).
    Link(String, String),
}

/// Plain text span.
pub fn t(s: impl Into<String>) -> Span {
    Span::Text(s.into())
}
/// Monospace span.
pub fn code(s: impl Into<String>) -> Span {
    Span::Code(s.into())
}
/// Emphasised span.
pub fn strong(s: impl Into<String>) -> Span {
    Span::Strong(s.into())
}

/// Link span to the element `id` of the same document.
pub fn link(text: impl Into<String>, id: impl Into<String>) -> Span {
    Span::Link(text.into(), id.into())
}

/// One finding of a [`Block::Verdict`]: a label, the finding, and the section that shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct VerdictRow {
    /// What the row answers ("Pick", "Robustness", …).
    pub label: String,
    /// The finding.
    pub text: Vec<Span>,
    /// The element id of the section with the details.
    pub section_id: String,
    /// That section's title.
    pub section_title: String,
}

/// Pass/fail colouring of a table cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Status {
    /// No colouring.
    #[default]
    Plain,
    /// A check that passed.
    Pass,
    /// A check that failed.
    Fail,
}

/// One table cell.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    /// The cell text.
    pub text: String,
    /// Colouring.
    pub status: Status,
}

impl Cell {
    /// A plain cell.
    pub fn plain(text: impl Into<String>) -> Self {
        Self {
            text: text.into(),
            status: Status::Plain,
        }
    }
    /// A cell coloured as a passed (`ok`) or failed check.
    pub fn check(text: impl Into<String>, ok: bool) -> Self {
        Self {
            text: text.into(),
            status: if ok { Status::Pass } else { Status::Fail },
        }
    }
}

impl From<String> for Cell {
    fn from(s: String) -> Self {
        Cell::plain(s)
    }
}
impl From<&str> for Cell {
    fn from(s: &str) -> Self {
        Cell::plain(s)
    }
}

/// A block of the document.
#[derive(Debug, Clone, PartialEq)]
pub enum Block {
    /// A titled section with an element id (HTML `<section id>`, Markdown anchor).
    Section {
        /// Element id.
        id: String,
        /// Heading level, 2–4.
        level: u8,
        /// Heading text.
        title: String,
        /// Content.
        blocks: Vec<Block>,
    },
    /// A paragraph.
    Para(Vec<Span>),
    /// A bulleted list, one item per entry.
    List(Vec<Vec<Span>>),
    /// A table; a column whose cells are all numbers (or "n/a") is right-aligned.
    Table {
        /// Caption shown above the table.
        caption: Option<String>,
        /// Column headers.
        header: Vec<String>,
        /// Rows; short rows are padded with empty cells.
        rows: Vec<Vec<Cell>>,
    },
    /// A plot: the SVG inline in HTML, a link to `file` in Markdown; or, if it was skipped,
    /// a notice with the reason (keeping the element id).
    Figure {
        /// Element id.
        id: String,
        /// Relative path of the SVG file (`plots/pareto.svg`).
        file: String,
        /// Figure title.
        title: String,
        /// Caption.
        caption: String,
        /// The SVG document, or why the plot was skipped.
        svg: Result<String, String>,
    },
    /// A highlighted note.
    Notice(Vec<Span>),
    /// The verdict box: the answer at a glance, each finding with a link to its section.
    /// HTML: `<aside id class="verdict">` (not a section, so not in the contents).
    Verdict {
        /// Element id.
        id: String,
        /// Heading text.
        title: String,
        /// The findings.
        rows: Vec<VerdictRow>,
    },
}

/// A whole report.
#[derive(Debug, Clone, PartialEq)]
pub struct Document {
    /// Title (`<h1>`).
    pub title: String,
    /// Content; top-level sections are listed in a table of contents.
    pub blocks: Vec<Block>,
}

// ---------------------------------------------------------------------------------------
// Markdown
// ---------------------------------------------------------------------------------------

fn md_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '\\' | '*' | '`' | '[' | ']' | '<' | '>' | '|' | '#' => {
                out.push('\\');
                out.push(c);
            }
            '\n' => out.push(' '),
            _ => out.push(c),
        }
    }
    out
}

fn md_spans(spans: &[Span]) -> String {
    let mut out = String::new();
    for s in spans {
        match s {
            Span::Text(x) => out.push_str(&md_escape(x)),
            Span::Strong(x) => {
                // CommonMark only closes `**` after a non-space: keep the spaces outside.
                let core = x.trim();
                if core.is_empty() {
                    out.push_str(x);
                } else {
                    let lead = &x[..x.len() - x.trim_start().len()];
                    let trail = &x[x.trim_end().len()..];
                    let _ = write!(out, "{lead}**{}**{trail}", md_escape(core));
                }
            }
            Span::Link(text, id) => {
                let _ = write!(out, "[{}](#{id})", md_escape(text));
            }
            Span::Code(x) => {
                let x = x.replace('\n', " ");
                if x.contains('`') {
                    let _ = write!(out, "`` {x} ``");
                } else {
                    let _ = write!(out, "`{x}`");
                }
            }
        }
    }
    out
}

fn is_numeric(text: &str) -> bool {
    let s = text
        .trim()
        .trim_end_matches('%')
        .trim()
        .trim_start_matches('+');
    s == crate::fmt::NA || (!s.is_empty() && s.parse::<f64>().is_ok())
}

fn numeric_columns(header: &[String], rows: &[Vec<Cell>]) -> Vec<bool> {
    (0..header.len())
        .map(|c| {
            let mut any = false;
            let all = rows.iter().all(|r| match r.get(c) {
                Some(cell) if cell.text.trim() != crate::fmt::NA => {
                    any = true;
                    is_numeric(&cell.text)
                }
                _ => true,
            });
            all && any
        })
        .collect()
}

fn toc(blocks: &[Block]) -> Vec<(String, String)> {
    blocks
        .iter()
        .filter_map(|b| match b {
            Block::Section { id, title, .. } => Some((id.clone(), title.clone())),
            _ => None,
        })
        .collect()
}

/// Render the document as GitHub-flavoured Markdown.
pub fn to_markdown(doc: &Document) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "# {}\n", md_escape(&doc.title));
    for b in doc
        .blocks
        .iter()
        .filter(|b| matches!(b, Block::Verdict { .. }))
    {
        md_block(&mut out, b);
    }
    let toc = toc(&doc.blocks);
    if !toc.is_empty() {
        out.push_str("Contents:\n\n");
        for (id, title) in &toc {
            let _ = writeln!(out, "- [{}](#{id})", md_escape(title));
        }
        out.push('\n');
    }
    for b in doc
        .blocks
        .iter()
        .filter(|b| !matches!(b, Block::Verdict { .. }))
    {
        md_block(&mut out, b);
    }
    while out.ends_with("\n\n") {
        out.pop();
    }
    out
}

fn md_block(out: &mut String, b: &Block) {
    match b {
        Block::Section {
            id,
            level,
            title,
            blocks,
        } => {
            let hashes = "#".repeat(usize::from((*level).clamp(2, 6)));
            let _ = writeln!(
                out,
                "<a id=\"{id}\"></a>\n\n{hashes} {}\n",
                md_escape(title)
            );
            for b in blocks {
                md_block(out, b);
            }
        }
        Block::Para(spans) => {
            let _ = writeln!(out, "{}\n", md_spans(spans));
        }
        Block::List(items) => {
            for item in items {
                let _ = writeln!(out, "- {}", md_spans(item));
            }
            out.push('\n');
        }
        Block::Table {
            caption,
            header,
            rows,
        } => {
            if let Some(c) = caption {
                let _ = writeln!(out, "*{}*\n", md_escape(c));
            }
            let numeric = numeric_columns(header, rows);
            let cells: Vec<String> = header.iter().map(|h| md_escape(h)).collect();
            let _ = writeln!(out, "| {} |", cells.join(" | "));
            let seps: Vec<&str> = numeric
                .iter()
                .map(|&n| if n { "---:" } else { "---" })
                .collect();
            let _ = writeln!(out, "| {} |", seps.join(" | "));
            for row in rows {
                let cells: Vec<String> = (0..header.len())
                    .map(|c| {
                        row.get(c)
                            .map_or_else(String::new, |cell| md_escape(&cell.text))
                    })
                    .collect();
                let _ = writeln!(out, "| {} |", cells.join(" | "));
            }
            out.push('\n');
        }
        Block::Figure {
            id,
            file,
            title,
            caption,
            svg,
        } => {
            let _ = writeln!(out, "<a id=\"{id}\"></a>\n");
            match svg {
                Ok(_) => {
                    let _ = writeln!(
                        out,
                        "![{}]({file})\n\n*{}.* {}\n",
                        md_escape(title),
                        md_escape(title),
                        md_escape(caption)
                    );
                }
                Err(reason) => {
                    let _ = writeln!(
                        out,
                        "> **Plot skipped ({}):** {}\n",
                        md_escape(title),
                        md_escape(reason)
                    );
                }
            }
        }
        Block::Notice(spans) => {
            let _ = writeln!(out, "> {}\n", md_spans(spans));
        }
        Block::Verdict { id, title, rows } => {
            let _ = writeln!(out, "<a id=\"{id}\"></a>\n\n## {}\n", md_escape(title));
            for r in rows {
                let _ = writeln!(
                    out,
                    "- **{}:** {} ([{}](#{}))",
                    md_escape(&r.label),
                    md_spans(&r.text),
                    md_escape(&r.section_title),
                    r.section_id
                );
            }
            out.push('\n');
        }
    }
}

// ---------------------------------------------------------------------------------------
// HTML
// ---------------------------------------------------------------------------------------

/// Escape text for HTML element content and attribute values.
pub fn html_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

fn html_spans(spans: &[Span]) -> String {
    let mut out = String::new();
    for s in spans {
        match s {
            Span::Text(x) => out.push_str(&html_escape(x)),
            Span::Strong(x) => {
                let _ = write!(out, "<strong>{}</strong>", html_escape(x));
            }
            Span::Code(x) => {
                let _ = write!(out, "<code>{}</code>", html_escape(x));
            }
            Span::Link(text, id) => {
                let _ = write!(
                    out,
                    "<a href=\"#{}\">{}</a>",
                    html_escape(id),
                    html_escape(text)
                );
            }
        }
    }
    out
}

const CSS: &str = "\
body{font-family:system-ui,'DejaVu Sans',Arial,sans-serif;font-size:15px;line-height:1.45;\
color:#1a1a1a;max-width:1100px;margin:0 auto;padding:1.5em 2em;background:#fff}\
h1{font-size:1.7em;border-bottom:2px solid #333;padding-bottom:.2em}\
h2{font-size:1.35em;margin-top:1.8em;border-bottom:1px solid #bbb;padding-bottom:.15em}\
h3{font-size:1.1em;margin-top:1.3em}\
table{border-collapse:collapse;margin:.2em 0 1.2em;font-size:.92em}\
p.caption{font-style:italic;margin:.8em 0 .2em}\
th,td{border:1px solid #bbb;padding:.25em .55em;vertical-align:top}\
th{background:#eef1f5;text-align:left}\
td.num{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}\
td.pass{background:#e6f4ea;color:#135c2a}\
td.fail{background:#fbe3e1;color:#8a1c12;font-weight:bold}\
figure{margin:1em 0 1.6em;break-inside:avoid}\
figure svg{width:100%;height:auto;max-width:1000px;border:1px solid #ddd}\
figcaption{font-size:.9em;color:#333;margin-top:.3em}\
.notice{background:#fff8e1;border-left:4px solid #e0a800;padding:.5em .8em;margin:.8em 0}\
code{font-family:'DejaVu Sans Mono',Consolas,monospace;font-size:.92em;background:#f3f3f3;\
padding:0 .2em}\
nav ul{columns:2}\
aside.verdict{border:2px solid #0072b2;background:#f2f8fc;padding:.4em 1.2em .8em;margin:1em 0 1.5em}\
aside.verdict h2{margin-top:.4em;border-bottom:none}\
aside.verdict dl{display:grid;grid-template-columns:max-content 1fr;gap:.35em 1em;margin:0}\
aside.verdict dt{font-weight:bold}aside.verdict dd{margin:0}\
a.more{font-size:.88em;white-space:nowrap}\
@media print{body{max-width:none;padding:0}h2{break-after:avoid}table{break-inside:avoid}}";

/// Render the document as one self-contained HTML page (inline CSS and SVG, no script).
pub fn to_html(doc: &Document) -> String {
    let mut out = String::new();
    let _ = write!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>{}</title>\n<style>{CSS}</style>\n</head>\n<body>\n<h1>{}</h1>\n",
        html_escape(&doc.title),
        html_escape(&doc.title)
    );
    for b in doc
        .blocks
        .iter()
        .filter(|b| matches!(b, Block::Verdict { .. }))
    {
        html_block(&mut out, b);
    }
    let toc = toc(&doc.blocks);
    if !toc.is_empty() {
        out.push_str("<nav><strong>Contents</strong>\n<ul>\n");
        for (id, title) in &toc {
            let _ = writeln!(
                out,
                "<li><a href=\"#{}\">{}</a></li>",
                html_escape(id),
                html_escape(title)
            );
        }
        out.push_str("</ul></nav>\n");
    }
    for b in doc
        .blocks
        .iter()
        .filter(|b| !matches!(b, Block::Verdict { .. }))
    {
        html_block(&mut out, b);
    }
    out.push_str("</body>\n</html>\n");
    out
}

fn html_block(out: &mut String, b: &Block) {
    match b {
        Block::Section {
            id,
            level,
            title,
            blocks,
        } => {
            let l = (*level).clamp(2, 6);
            let _ = writeln!(
                out,
                "<section id=\"{}\">\n<h{l}>{}</h{l}>",
                html_escape(id),
                html_escape(title)
            );
            for b in blocks {
                html_block(out, b);
            }
            out.push_str("</section>\n");
        }
        Block::Para(spans) => {
            let _ = writeln!(out, "<p>{}</p>", html_spans(spans));
        }
        Block::List(items) => {
            out.push_str("<ul>\n");
            for item in items {
                let _ = writeln!(out, "<li>{}</li>", html_spans(item));
            }
            out.push_str("</ul>\n");
        }
        Block::Table {
            caption,
            header,
            rows,
        } => {
            let numeric = numeric_columns(header, rows);
            // The caption is a paragraph above the table, not a <caption>, so a narrow
            // table does not squeeze it into a column.
            if let Some(c) = caption {
                let _ = writeln!(out, "<p class=\"caption\">{}</p>", html_escape(c));
            }
            out.push_str("<table>\n");
            out.push_str("<thead><tr>");
            for h in header {
                let _ = write!(out, "<th>{}</th>", html_escape(h));
            }
            out.push_str("</tr></thead>\n<tbody>\n");
            for row in rows {
                out.push_str("<tr>");
                for (c, is_num) in numeric.iter().enumerate() {
                    let cell = row.get(c).cloned().unwrap_or_else(|| Cell::plain(""));
                    let mut classes = Vec::new();
                    if *is_num {
                        classes.push("num");
                    }
                    match cell.status {
                        Status::Pass => classes.push("pass"),
                        Status::Fail => classes.push("fail"),
                        Status::Plain => {}
                    }
                    if classes.is_empty() {
                        let _ = write!(out, "<td>{}</td>", html_escape(&cell.text));
                    } else {
                        let _ = write!(
                            out,
                            "<td class=\"{}\">{}</td>",
                            classes.join(" "),
                            html_escape(&cell.text)
                        );
                    }
                }
                out.push_str("</tr>\n");
            }
            out.push_str("</tbody>\n</table>\n");
        }
        Block::Figure {
            id,
            file,
            title,
            caption,
            svg,
        } => match svg {
            Ok(svg) => {
                let _ = writeln!(
                    out,
                    "<figure id=\"{}\" data-file=\"{}\">\n{}\n<figcaption><strong>{}.</strong> {}</figcaption>\n</figure>",
                    html_escape(id),
                    html_escape(file),
                    svg.trim(),
                    html_escape(title),
                    html_escape(caption)
                );
            }
            Err(reason) => {
                let _ = writeln!(
                    out,
                    "<div id=\"{}\" class=\"notice\"><strong>Plot skipped ({}):</strong> {}</div>",
                    html_escape(id),
                    html_escape(title),
                    html_escape(reason)
                );
            }
        },
        Block::Notice(spans) => {
            let _ = writeln!(out, "<div class=\"notice\">{}</div>", html_spans(spans));
        }
        Block::Verdict { id, title, rows } => {
            let _ = writeln!(
                out,
                "<aside id=\"{}\" class=\"verdict\">\n<h2>{}</h2>\n<dl>",
                html_escape(id),
                html_escape(title)
            );
            for r in rows {
                let _ = writeln!(
                    out,
                    "<dt>{}</dt><dd>{} <a class=\"more\" href=\"#{}\">({})</a></dd>",
                    html_escape(&r.label),
                    html_spans(&r.text),
                    html_escape(&r.section_id),
                    html_escape(&r.section_title)
                );
            }
            out.push_str("</dl>\n</aside>\n");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Document {
        Document {
            title: "T <1>".into(),
            blocks: vec![Block::Section {
                id: "s".into(),
                level: 2,
                title: "Sec | 1".into(),
                blocks: vec![
                    Block::Para(vec![t("a*b "), code("x_y"), strong(" c")]),
                    Block::Table {
                        caption: Some("cap".into()),
                        header: vec!["name".into(), "value".into()],
                        rows: vec![
                            vec!["a|b".into(), "1.5".into()],
                            vec![Cell::check("ok", true), "n/a".into()],
                        ],
                    },
                    Block::Figure {
                        id: "f".into(),
                        file: "plots/f.svg".into(),
                        title: "F".into(),
                        caption: "c".into(),
                        svg: Err("no data".into()),
                    },
                ],
            }],
        }
    }

    #[test]
    fn markdown_escapes_and_aligns() {
        let md = to_markdown(&sample());
        assert!(md.contains("# T \\<1\\>"));
        assert!(md.contains("a\\*b `x_y` **c**"));
        assert!(md.contains("| a\\|b | 1.5 |"));
        assert!(md.contains("| --- | ---: |"));
        assert!(md.contains("Plot skipped (F):** no data"));
    }

    #[test]
    fn the_verdict_comes_first_wherever_it_stands() {
        let mut doc = sample();
        doc.blocks.push(Block::Verdict {
            id: "verdict".into(),
            title: "Verdict".into(),
            rows: vec![VerdictRow {
                label: "Pick".into(),
                text: vec![strong("6E"), t(" <x>")],
                section_id: "s".into(),
                section_title: "Sec".into(),
            }],
        });
        let html = to_html(&doc);
        let (v, s) = (
            html.find("<aside id=\"verdict\"").unwrap(),
            html.find("<section").unwrap(),
        );
        assert!(v < s && v < html.find("<nav").unwrap());
        assert!(html.contains("<a class=\"more\" href=\"#s\">(Sec)</a>"));
        assert!(html.contains("<strong>6E</strong> &lt;x&gt;"));
        let md = to_markdown(&doc);
        let (v, c) = (
            md.find("## Verdict").unwrap(),
            md.find("Contents:").unwrap(),
        );
        assert!(v < c);
        assert!(
            md.contains("- **Pick:** **6E** \\<x\\> ([Sec](#s))"),
            "{md}"
        );
    }

    #[test]
    fn html_escapes_and_keeps_ids() {
        let html = to_html(&sample());
        assert!(html.contains("<h1>T &lt;1&gt;</h1>"));
        assert!(html.contains("<section id=\"s\">"));
        assert!(html.contains("<td class=\"pass\">ok</td>"));
        assert!(html.contains("<td class=\"num\">1.5</td>"));
        assert!(html.contains("<div id=\"f\" class=\"notice\">"));
        assert!(!html.contains("<script"));
    }
}
