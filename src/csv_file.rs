//! The user's CSV files (logs to import, tracker points, targets): records
//! with the line they start on, past blank and comment lines, and numbers
//! that must be finite, with an error naming the file and the place.

use crate::error::{Error, Result};
use std::path::Path;

/// The records of `text` with their line numbers, past blank and comment
/// lines (a comment may be indented).
pub(crate) fn records<'a>(
    file: &'a Path,
    text: &'a str,
) -> impl Iterator<Item = Result<(usize, csv::StringRecord)>> + 'a {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    // The csv crate places a record where the previous one ended, before the
    // blank and comment lines between them: skip those, then count lines.
    let (mut byte, mut line) = (0, 1);
    let mut line_at = move |p: Option<&csv::Position>| {
        let mut at = p.map_or(0, |p| p.byte() as usize).min(text.len());
        while let Some(rest) = text.get(at..)
            && (rest.starts_with(['#', '\n']) || rest.starts_with("\r\n"))
        {
            at += rest.find('\n').map_or(rest.len(), |i| i + 1);
        }
        if at >= byte {
            line += text.as_bytes()[byte..at]
                .iter()
                .filter(|&&b| b == b'\n')
                .count();
            byte = at;
        }
        line
    };
    csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(text.as_bytes())
        .into_records()
        .filter_map(move |r| match r {
            Err(e) => {
                let line = line_at(e.position());
                Some(Err(Error::at(file, format!("line {line}"), e.to_string())))
            }
            Ok(r) if r.len() == 1 && r[0].is_empty() => None,
            Ok(r) if r[0].starts_with('#') => None,
            Ok(r) => Some(Ok((line_at(r.position()), r))),
        })
}

/// `field` as a finite number, else an error at `place` of `file` that says
/// it expected `what`.
pub(crate) fn number(file: &Path, place: String, field: &str, what: &str) -> Result<f64> {
    field
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| Error::at(file, place, format!("expected {what}, found `{field}`")))
}
