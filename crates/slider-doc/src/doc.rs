//! A document (the report, a sweep's summary) as a list of blocks, written as Markdown
//! (`report.md`, `summary.md`: figures linked) and as HTML (`report.html`, self-contained:
//! figures embedded as base64 PNG data URIs, styles inline, no script).
//!
//! Text in paragraphs and table cells is a small Markdown subset: `code`, **bold**,
//! *emphasis*, blank-line separated paragraphs and `- ` lists; the HTML writer converts
//! exactly that and escapes everything else. Tables are written by [`markdown_table`]
//! (cells escaped: `|` as `\|`, newlines as spaces; a column of numbers is right-aligned,
//! the rule the HTML writer applies per cell). Level-1 headings become a contents list
//! under the title.

use std::path::{Path, PathBuf};

/// Why a document could not be written.
#[derive(Debug, thiserror::Error)]
pub enum DocError {
    /// A figure's PNG, to be embedded in the HTML, cannot be read.
    #[error("cannot read figure {}: {source}", path.display())]
    ReadFigure {
        /// The PNG file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

/// Whether a cell reads as a number (or `-`, no value): right-aligned.
fn is_numeric(c: &str) -> bool {
    c == "-" || c.trim().parse::<f64>().is_ok()
}

/// A Markdown table: the header, the alignment row (`---:` for a column whose body
/// cells are all numbers or `-`, else `---`), the rows; cells escaped.
pub fn markdown_table(header: &[String], rows: &[Vec<String>]) -> String {
    let cell = |c: &str| c.replace('|', "\\|").replace('\n', " ");
    let line = |cells: &[String]| {
        format!(
            "| {} |\n",
            cells
                .iter()
                .map(|c| cell(c))
                .collect::<Vec<_>>()
                .join(" | ")
        )
    };
    let mut s = line(header);
    s += "|";
    for k in 0..header.len() {
        let right =
            !rows.is_empty() && rows.iter().all(|r| r.get(k).is_some_and(|c| is_numeric(c)));
        s += if right { "---:|" } else { "---|" };
    }
    s += "\n";
    for r in rows {
        s += &line(r);
    }
    s
}

/// One block of the report.
#[derive(Debug, Clone)]
pub enum Block {
    /// Level 1-4, text.
    Heading(u8, String),
    /// Markdown text (paragraphs separated by blank lines, `- ` lists).
    Text(String),
    /// A table; a named one is also written as `tables/<name>.csv`.
    Table {
        /// The CSV file's stem under `tables/`, if the table is named.
        name: Option<String>,
        /// Column titles.
        header: Vec<String>,
        /// Body rows, cells as Markdown text.
        rows: Vec<Vec<String>>,
    },
    /// A figure: the PNG (and SVG) paths relative to the report's directory.
    Figure {
        /// Caption, Markdown text.
        caption: String,
        /// The PNG, linked in Markdown and embedded in HTML.
        png: PathBuf,
        /// The SVG, linked next to the PNG when there is one.
        svg: Option<PathBuf>,
    },
    /// A block of literal text, collapsible in HTML.
    Code {
        /// The one line shown before the text (the `<summary>` of the HTML `<details>`).
        summary: String,
        /// The language of the Markdown code fence (`toml`, `text`).
        lang: String,
        /// The literal text.
        text: String,
    },
}

/// A report.
#[derive(Debug, Clone, Default)]
pub struct Doc {
    /// The title, the level-1 heading of the page.
    pub title: String,
    /// The blocks, in order.
    pub blocks: Vec<Block>,
}

impl Doc {
    /// Appends a heading of `level` (1 to 4).
    pub fn h(&mut self, level: u8, text: impl Into<String>) {
        self.blocks.push(Block::Heading(level, text.into()));
    }
    /// Appends a paragraph of Markdown text.
    pub fn p(&mut self, text: impl Into<String>) {
        self.blocks.push(Block::Text(text.into()));
    }
    /// Appends a table.
    pub fn table(&mut self, header: Vec<String>, rows: Vec<Vec<String>>) {
        self.blocks.push(Block::Table {
            name: None,
            header,
            rows,
        });
    }
    /// Appends a table named `name` (written also as `tables/<name>.csv` by the report).
    pub fn named_table(&mut self, name: &str, header: Vec<String>, rows: Vec<Vec<String>>) {
        self.blocks.push(Block::Table {
            name: Some(name.to_string()),
            header,
            rows,
        });
    }
    /// Appends a figure; paths relative to the document's directory.
    pub fn figure(&mut self, caption: impl Into<String>, png: PathBuf, svg: Option<PathBuf>) {
        self.blocks.push(Block::Figure {
            caption: caption.into(),
            png,
            svg,
        });
    }
    /// Appends a block of literal text, collapsible in HTML.
    pub fn code(&mut self, summary: impl Into<String>, lang: &str, text: impl Into<String>) {
        self.blocks.push(Block::Code {
            summary: summary.into(),
            lang: lang.into(),
            text: text.into(),
        });
    }

    /// `report.md`.
    pub fn to_markdown(&self) -> String {
        let mut s = format!("# {}\n\n", self.title);
        s += &self.contents(|id, text| format!("[{text}](#{id})"));
        for b in &self.blocks {
            match b {
                Block::Heading(l, t) => {
                    s += &format!("{} {}\n\n", "#".repeat(*l as usize + 1), t);
                }
                Block::Text(t) => s += &format!("{}\n\n", t.trim_end()),
                Block::Table { header, rows, .. } => {
                    s += &markdown_table(header, rows);
                    s += "\n";
                }
                Block::Figure { caption, png, svg } => {
                    s += &format!("![{}]({})\n\n", caption, url(png));
                    s += &format!("*{caption}*");
                    if let Some(svg) = svg {
                        s += &format!(" ([SVG]({}))", url(svg));
                    }
                    s += "\n\n";
                }
                Block::Code {
                    summary,
                    lang,
                    text,
                } => {
                    let fence = if text.contains("```") { "~~~~" } else { "```" };
                    s += &format!(
                        "{summary}:\n\n{fence}{lang}\n{}\n{fence}\n\n",
                        text.trim_end()
                    );
                }
            }
        }
        s
    }

    /// Level-2 headings (the report's sections) as a contents list.
    fn contents(&self, link: impl Fn(&str, &str) -> String) -> String {
        let items: Vec<String> = self
            .blocks
            .iter()
            .filter_map(|b| match b {
                Block::Heading(1, t) => Some(format!("- {}", link(&anchor(t), t))),
                _ => None,
            })
            .collect();
        if items.is_empty() {
            String::new()
        } else {
            format!("{}\n\n", items.join("\n"))
        }
    }

    /// `report.html`; the PNGs are read from `base` (the report's directory) and embedded.
    pub fn to_html(&self, base: &Path) -> Result<String, DocError> {
        let mut s = String::new();
        s += "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n";
        s += &format!("<title>{}</title>\n", escape(&self.title));
        s += "<style>\n";
        s += STYLE;
        s += "</style>\n</head>\n<body>\n";
        s += &format!("<h1>{}</h1>\n", inline(&self.title));
        let toc = self.contents(|id, text| format!("<a href=\"#{id}\">{}</a>", inline(text)));
        if !toc.is_empty() {
            s += "<nav><ul>\n";
            for line in toc.lines().filter(|l| !l.is_empty()) {
                s += &format!("<li>{}</li>\n", line.trim_start_matches("- "));
            }
            s += "</ul></nav>\n";
        }
        for b in &self.blocks {
            match b {
                Block::Heading(l, t) => {
                    let l = (*l as usize + 1).min(6);
                    s += &format!("<h{l} id=\"{}\">{}</h{l}>\n", anchor(t), inline(t));
                }
                Block::Text(t) => s += &paragraphs(t),
                Block::Table { header, rows, .. } => {
                    s += "<div class=\"scroll\"><table>\n<thead><tr>";
                    for c in header {
                        s += &format!("<th>{}</th>", inline(c));
                    }
                    s += "</tr></thead>\n<tbody>\n";
                    for r in rows {
                        s += "<tr>";
                        for c in r {
                            if is_numeric(c) {
                                s += &format!("<td class=\"num\">{}</td>", inline(c));
                            } else {
                                s += &format!("<td>{}</td>", inline(c));
                            }
                        }
                        s += "</tr>\n";
                    }
                    s += "</tbody></table></div>\n";
                }
                Block::Figure { caption, png, .. } => {
                    let path = base.join(png);
                    let bytes = std::fs::read(&path).map_err(|source| DocError::ReadFigure {
                        path: path.clone(),
                        source,
                    })?;
                    s += &format!(
                        "<figure><img alt=\"{}\" src=\"data:image/png;base64,{}\"><figcaption>{}</figcaption></figure>\n",
                        escape(caption),
                        base64(&bytes),
                        inline(caption)
                    );
                }
                Block::Code { summary, text, .. } => {
                    s += &format!(
                        "<details><summary>{}</summary>\n<pre><code>{}</code></pre>\n</details>\n",
                        inline(summary),
                        escape(text.trim_end())
                    );
                }
            }
        }
        s += "</body>\n</html>\n";
        Ok(s)
    }
}

const STYLE: &str = "body { font-family: 'DejaVu Sans', Helvetica, Arial, sans-serif; max-width: 1200px; margin: 2em auto; padding: 0 1em; line-height: 1.45; color: #222; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.9em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.55em; text-align: left; vertical-align: top; }
th { background: #eee; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
div.scroll { overflow-x: auto; }
figure { margin: 1.2em 0; }
figure img { width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { font-style: italic; font-size: 0.9em; }
pre { background: #f6f6f6; padding: 0.8em; overflow-x: auto; font-size: 0.85em; }
code { background: #f2f2f2; padding: 0 0.2em; }
details { margin: 0.4em 0; }
nav ul { columns: 2; }
";

/// A path as a Markdown link target (forward slashes, spaces escaped).
fn url(p: &Path) -> String {
    p.components()
        .map(|c| c.as_os_str().to_string_lossy().replace(' ', "%20"))
        .collect::<Vec<_>>()
        .join("/")
}

/// The HTML id of a heading (GitHub's rule for plain text: lower case, spaces to `-`,
/// other punctuation dropped).
pub fn anchor(text: &str) -> String {
    text.chars()
        .filter_map(|c| {
            if c.is_alphanumeric() || c == '-' || c == '_' {
                Some(c.to_ascii_lowercase())
            } else if c == ' ' {
                Some('-')
            } else {
                None
            }
        })
        .collect()
}

/// HTML-escapes text.
pub fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o += "&amp;",
            '<' => o += "&lt;",
            '>' => o += "&gt;",
            '"' => o += "&quot;",
            _ => o.push(c),
        }
    }
    o
}

/// Inline Markdown to HTML: `code`, **bold**, *emphasis* (a `*` next to a space is kept
/// as a star); everything else escaped.
pub fn inline(s: &str) -> String {
    let mut out = String::new();
    let chars: Vec<char> = s.chars().collect();
    let mut i = 0;
    let mut bold = false;
    let mut em = false;
    while i < chars.len() {
        let c = chars[i];
        if c == '`' {
            if let Some(j) = (i + 1..chars.len()).find(|&j| chars[j] == '`') {
                let code: String = chars[i + 1..j].iter().collect();
                out += &format!("<code>{}</code>", escape(&code));
                i = j + 1;
                continue;
            }
        } else if c == '*' && chars.get(i + 1) == Some(&'*') {
            let next = chars.get(i + 2).copied().unwrap_or(' ');
            if bold || !next.is_whitespace() {
                out += if bold { "</strong>" } else { "<strong>" };
                bold = !bold;
                i += 2;
                continue;
            }
        } else if c == '*' {
            let next = chars.get(i + 1).copied().unwrap_or(' ');
            let prev = if i > 0 { chars[i - 1] } else { ' ' };
            let opens = !em && !next.is_whitespace();
            let closes = em && !prev.is_whitespace();
            if opens || closes {
                out += if em { "</em>" } else { "<em>" };
                em = !em;
                i += 1;
                continue;
            }
        }
        out += &escape(&c.to_string());
        i += 1;
    }
    if em {
        out += "</em>";
    }
    if bold {
        out += "</strong>";
    }
    out
}

/// Markdown paragraphs and `- ` lists to HTML.
fn paragraphs(text: &str) -> String {
    let mut s = String::new();
    for para in text.split("\n\n").map(str::trim).filter(|p| !p.is_empty()) {
        let lines: Vec<&str> = para.lines().map(str::trim).collect();
        if lines.iter().all(|l| l.starts_with("- ")) {
            s += "<ul>\n";
            for l in lines {
                s += &format!("<li>{}</li>\n", inline(&l[2..]));
            }
            s += "</ul>\n";
        } else {
            s += &format!("<p>{}</p>\n", inline(&lines.join(" ")));
        }
    }
    s
}

/// Standard base64 with padding.
pub fn base64(bytes: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut o = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for ch in bytes.chunks(3) {
        let b = [ch[0], *ch.get(1).unwrap_or(&0), *ch.get(2).unwrap_or(&0)];
        let n = ((b[0] as u32) << 16) | ((b[1] as u32) << 8) | b[2] as u32;
        o.push(T[(n >> 18) as usize & 63] as char);
        o.push(T[(n >> 12) as usize & 63] as char);
        o.push(if ch.len() > 1 {
            T[(n >> 6) as usize & 63] as char
        } else {
            '='
        });
        o.push(if ch.len() > 2 {
            T[n as usize & 63] as char
        } else {
            '='
        });
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_known_values() {
        // RFC 4648 test vectors
        for (a, b) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(a.as_bytes()), b);
        }
    }

    #[test]
    fn tables_escape_cells_and_right_align_number_columns() {
        let h = vec!["name".to_string(), "n".to_string(), "rate".to_string()];
        let rows = vec![
            vec![
                "a|b".to_string(),
                "3".to_string(),
                "50.0% (1/2)".to_string(),
            ],
            vec!["c\nd".to_string(), "-".to_string(), "1e-3".to_string()],
        ];
        assert_eq!(
            markdown_table(&h, &rows),
            "| name | n | rate |\n|---|---:|---|\n| a\\|b | 3 | 50.0% (1/2) |\n| c d | - | 1e-3 |\n"
        );
        // no rows: nothing to align by
        assert_eq!(
            markdown_table(&h, &[]),
            "| name | n | rate |\n|---|---|---|\n"
        );
    }

    #[test]
    fn inline_markdown() {
        assert_eq!(
            inline("a `x<y` **b** *c* 2 * 3 <d>"),
            "a <code>x&lt;y</code> <strong>b</strong> <em>c</em> 2 * 3 &lt;d&gt;"
        );
        assert_eq!(
            anchor("Table 3: tracking (BLF vs ASMC)"),
            "table-3-tracking-blf-vs-asmc"
        );
    }
}
