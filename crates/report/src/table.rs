//! A small table: a title, a header and rows of text, rendered as aligned text, markdown or HTML.

#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    pub title: String,
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
    /// A note printed under the table.
    pub note: Option<String>,
}

impl Table {
    pub fn new(title: &str, header: &[&str]) -> Self {
        Self { title: title.into(), header: header.iter().map(|s| s.to_string()).collect(), ..Self::default() }
    }

    pub fn row(&mut self, cells: Vec<String>) {
        self.rows.push(cells);
    }

    fn widths(&self) -> Vec<usize> {
        let mut w: Vec<usize> = self.header.iter().map(|h| h.chars().count()).collect();
        for r in &self.rows {
            for (i, c) in r.iter().enumerate() {
                if i < w.len() {
                    w[i] = w[i].max(c.chars().count());
                }
            }
        }
        w
    }

    /// Whether a column holds numbers (right-aligned in text): every cell starts with a digit or a sign.
    fn numeric(&self, col: usize) -> bool {
        col > 0
            && self.rows.iter().all(|r| {
                r.get(col)
                    .is_none_or(|c| c.is_empty() || c.starts_with(|ch: char| ch.is_ascii_digit() || "+-<".contains(ch)))
            })
    }

    /// Aligned plain text: numeric columns right, the others left.
    pub fn to_text(&self) -> String {
        let w = self.widths();
        let numeric: Vec<bool> = (0..w.len()).map(|c| self.numeric(c)).collect();
        let line = |cells: &[String]| {
            cells
                .iter()
                .enumerate()
                .map(|(i, c)| {
                    let pad = w[i].saturating_sub(c.chars().count());
                    if numeric[i] {
                        format!("{}{c}", " ".repeat(pad))
                    } else {
                        format!("{c}{}", " ".repeat(pad))
                    }
                })
                .collect::<Vec<_>>()
                .join("  ")
                .trim_end()
                .to_string()
        };
        let total: usize = w.iter().sum::<usize>() + 2 * w.len().saturating_sub(1);
        let mut out = format!("{}\n{}\n{}\n{}\n", self.title, "=".repeat(total), line(&self.header), "-".repeat(total));
        for r in &self.rows {
            out.push_str(&line(r));
            out.push('\n');
        }
        if let Some(note) = &self.note {
            out.push_str(note);
            out.push('\n');
        }
        out
    }

    /// A GitHub-flavoured markdown table.
    pub fn to_markdown(&self) -> String {
        let esc = |s: &str| s.replace('|', "\\|");
        let mut out = format!(
            "**{}**\n\n| {} |\n|{}|\n",
            self.title,
            self.header.iter().map(|h| esc(h)).collect::<Vec<_>>().join(" | "),
            self.header.iter().map(|_| " --- ").collect::<Vec<_>>().join("|")
        );
        for r in &self.rows {
            out.push_str(&format!("| {} |\n", r.iter().map(|c| esc(c)).collect::<Vec<_>>().join(" | ")));
        }
        if let Some(note) = &self.note {
            out.push_str(&format!("\n{note}\n"));
        }
        out
    }

    /// An HTML table (text escaped).
    pub fn to_html(&self) -> String {
        let esc = crate::escape_html;
        let mut out = format!("<table>\n<caption>{}</caption>\n<thead><tr>", esc(&self.title));
        for h in &self.header {
            out.push_str(&format!("<th>{}</th>", esc(h)));
        }
        out.push_str("</tr></thead>\n<tbody>\n");
        for r in &self.rows {
            out.push_str("<tr>");
            for c in r {
                out.push_str(&format!("<td>{}</td>", esc(c)));
            }
            out.push_str("</tr>\n");
        }
        out.push_str("</tbody>\n</table>\n");
        if let Some(note) = &self.note {
            out.push_str(&format!("<p class=\"note\">{}</p>\n", esc(note)));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_aligned_text_and_escaped_html() {
        let mut t = Table::new("T", &["a", "bb"]);
        t.row(vec!["x<y".into(), "1".into()]);
        assert!(t.to_text().contains("x<y   1"));
        assert!(t.to_html().contains("<td>x&lt;y</td>"));
        assert!(t.to_markdown().contains("| x<y | 1 |"));
    }
}
