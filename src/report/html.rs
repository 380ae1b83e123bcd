//! One self-contained HTML page from a Markdown report: the Markdown rendered
//! by pulldown-cmark (tables included), each image that names one of the
//! report's figures replaced by the figure's SVG inline, and a style sheet in
//! the page. Nothing is fetched: the page's content security policy forbids
//! every load, so a figure left as a link would show as a console error.

use super::Figure;
use super::plot::escape;
use pulldown_cmark::{CowStr, Event, Options, Parser, Tag, TagEnd};

const STYLE: &str = "\
body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222;line-height:1.4}\
table{border-collapse:collapse;margin:1em 0;font-size:0.9em}\
th,td{border:1px solid #ccc;padding:0.25em 0.6em;text-align:right}\
th{background:#f3f3f3}td:first-child,th:first-child{text-align:left}\
pre{background:#f7f7f7;padding:0.8em;overflow-x:auto;font-size:0.85em}\
figure{margin:1.5em 0}figure svg{max-width:100%;height:auto}\
figcaption{color:#555;font-size:0.9em}";

/// The page of `markdown` titled `title`, with `figures` inline where the
/// Markdown shows them (`![caption](file)`).
pub(crate) fn page(title: &str, markdown: &str, figures: &[Figure]) -> String {
    let mut events: Vec<Event<'_>> = Vec::new();
    // Inside an image whose figure is inlined: its alt text is the caption, already written.
    let mut skipping = false;
    for event in Parser::new_ext(markdown, Options::ENABLE_TABLES) {
        match event {
            Event::Start(Tag::Image { ref dest_url, .. }) => {
                if let Some(f) = figures.iter().find(|f| f.file == dest_url.as_ref()) {
                    events.push(Event::InlineHtml(CowStr::from(format!(
                        "<figure>{}<figcaption>{}</figcaption></figure>",
                        f.svg.trim_end(),
                        escape(&f.caption)
                    ))));
                    skipping = true;
                } else {
                    events.push(event);
                }
            }
            Event::End(TagEnd::Image) if skipping => skipping = false,
            _ if skipping => {}
            _ => events.push(event),
        }
    }
    let mut body = String::new();
    pulldown_cmark::html::push_html(&mut body, events.into_iter());
    // A figure alone on its line is a paragraph to Markdown, but a block in HTML.
    let body = body
        .replace("<p><figure>", "<figure>")
        .replace("</figure></p>", "</figure>");
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; style-src 'unsafe-inline'\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n{body}</body>\n</html>\n",
        escape(title)
    )
}
