//! The self-contained HTML report: one file, figures inline as SVG, no network requests.

use crate::figures::Figure;
use crate::Table;

use crate::escape_html as esc;

const STYLE: &str = r#"
body { font-family: "DejaVu Sans", Helvetica, Arial, sans-serif; max-width: 1100px; margin: 2em auto; padding: 0 1em; color: #111; line-height: 1.45; }
h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: .2em; margin-top: 2em; }
table { border-collapse: collapse; margin: 1em 0 .3em; font-size: .86em; }
caption { text-align: left; font-weight: bold; padding-bottom: .4em; }
th, td { border-bottom: 1px solid #ddd; padding: .25em .6em; text-align: left; vertical-align: top; }
th { background: #f3f3f3; }
td:not(:first-child) { font-variant-numeric: tabular-nums; }
p.note { font-size: .85em; color: #444; white-space: pre-line; }
figure { margin: 2em 0; } figure svg { width: 100%; max-width: 900px; height: auto; border: 1px solid #eee; }
figcaption { font-size: .9em; color: #333; } dl { display: grid; grid-template-columns: max-content auto; gap: .2em 1em; }
dt { font-weight: bold; } nav a { margin-right: 1em; }
"#;

/// The integrity check the browser test reads: it counts the drawn figures and records script
/// errors on the body element.
const CHECK: &str = r#"
(function () {
  var errors = 0;
  window.addEventListener('error', function () { errors += 1; document.body.dataset.errors = String(errors); });
  function check() {
    var drawn = 0;
    document.querySelectorAll('figure svg').forEach(function (svg) { if (svg.querySelectorAll('*').length > 5 && svg.getBoundingClientRect().width > 100) { drawn += 1; } });
    document.body.dataset.figures = String(drawn);
    document.body.dataset.tables = String(document.querySelectorAll('table').length);
    document.body.dataset.errors = String(errors);
  }
  if (document.readyState === 'loading') { document.addEventListener('DOMContentLoaded', check); } else { check(); }
})();
"#;

/// The whole page: run parameters, every table, every figure.
pub fn report(title: &str, params: &[(String, String)], tables: &[Table], figures: &[Figure]) -> String {
    let mut out = String::new();
    out.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    out.push_str("<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; style-src 'unsafe-inline'; script-src 'unsafe-inline'; img-src data:\">\n");
    out.push_str(&format!("<title>{}</title>\n<style>{STYLE}</style>\n</head>\n", esc(title)));
    out.push_str(&format!("<body data-expected-figures=\"{}\">\n", figures.len()));
    out.push_str(&format!("<h1>{}</h1>\n", esc(title)));
    out.push_str("<nav><a href=\"#run\">Run</a><a href=\"#tables\">Tables</a><a href=\"#figures\">Figures</a></nav>\n");
    out.push_str("<h2 id=\"run\">Run</h2>\n<dl>\n");
    for (k, v) in params {
        out.push_str(&format!("<dt>{}</dt><dd>{}</dd>\n", esc(k), esc(v)));
    }
    out.push_str("</dl>\n<h2 id=\"tables\">Tables</h2>\n");
    for t in tables {
        out.push_str(&t.to_html());
    }
    out.push_str("<h2 id=\"figures\">Figures</h2>\n");
    for f in figures {
        let svg = f.svg.trim_start_matches(|c: char| c != '<');
        let svg = match svg.find("<svg") {
            Some(i) => &svg[i..],
            None => svg,
        };
        out.push_str(&format!(
            "<figure id=\"{}\">\n{}\n<figcaption><b>{}</b> {}</figcaption>\n</figure>\n",
            esc(&f.name),
            svg,
            esc(&f.title),
            esc(&f.caption)
        ));
    }
    out.push_str(&format!("<script>{CHECK}</script>\n</body>\n</html>\n"));
    out
}
