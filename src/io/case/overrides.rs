//! `--set key=value` overrides applied to a case text, and the positions of keys in
//! it for the error messages.

use super::*;

// ----- Overrides and positions --------------------------------------------------------

/// Applies `key.path=value` overrides to the case text. The value is read as a TOML
/// value (`3`, `1e-4`, `"upwind"`, `[0, 1]`), or as a string when it is not one.
pub(super) fn apply_overrides(
    text: &str,
    file: &str,
    overrides: &[String],
) -> Result<String, CaseError> {
    if overrides.is_empty() {
        return Ok(text.to_string());
    }
    let err = |key: Option<String>, message: String| CaseError {
        file: file.to_string(),
        line: None,
        column: None,
        key,
        message,
    };
    let mut doc: toml_edit::DocumentMut = text.parse().map_err(|e: toml_edit::TomlError| {
        let (line, column) = e.span().map(|s| line_col(text, s.start)).unzip();
        CaseError {
            file: file.to_string(),
            line,
            column,
            key: None,
            message: e.message().to_string(),
        }
    })?;
    for o in overrides {
        let Some((key, value)) = o.split_once('=') else {
            return Err(err(
                None,
                format!("--set `{o}` is not of the form key=value"),
            ));
        };
        let key = key.trim();
        let parts: Vec<&str> = key.split('.').map(str::trim).collect();
        if parts.iter().any(|p| p.is_empty()) {
            return Err(err(
                Some(key.to_string()),
                format!("--set `{o}`: the key is not a dotted path like grid.nx"),
            ));
        }
        let value: toml_edit::Value = value
            .trim()
            .parse()
            .unwrap_or_else(|_| toml_edit::Value::from(value.trim().to_string()));
        let mut item = doc.as_item_mut();
        for (k, part) in parts.iter().enumerate() {
            let last = k + 1 == parts.len();
            let Some(table) = item.as_table_like_mut() else {
                return Err(err(
                    Some(key.to_string()),
                    format!("--set `{o}`: `{}` is not a table", parts[..k].join(".")),
                ));
            };
            if last {
                table.insert(part, toml_edit::Item::Value(value.clone()));
                break;
            }
            if table.get(part).is_none() {
                table.insert(part, toml_edit::Item::Table(toml_edit::Table::new()));
            }
            item = table.get_mut(part).unwrap();
        }
    }
    Ok(doc.to_string())
}

/// 1-based (line, column) of a byte offset.
pub(super) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// The span of the key at a dotted path (the deepest part that exists); a part may
/// index an array of tables, `injection[1]`.
pub(super) fn span_of(root: &toml_edit::Table, path: &str) -> Option<std::ops::Range<usize>> {
    let mut table: &dyn toml_edit::TableLike = root;
    let mut span = None;
    for part in path.split('.') {
        let (name, index) = match part.split_once('[') {
            Some((n, rest)) => (n, rest.trim_end_matches(']').parse::<usize>().ok()),
            None => (part, None),
        };
        let Some((key, item)) = table.get_key_value(name) else {
            break;
        };
        span = key.span().or_else(|| item.span()).or(span);
        let next: Option<&dyn toml_edit::TableLike> = match (index, item) {
            (Some(k), toml_edit::Item::ArrayOfTables(a)) => {
                if let Some(s) = a.get(k).and_then(|t| t.span()) {
                    span = Some(s);
                }
                a.get(k).map(|t| t as &dyn toml_edit::TableLike)
            }
            (Some(k), toml_edit::Item::Value(toml_edit::Value::Array(a))) => {
                if let Some(s) = a.get(k).and_then(|v| v.span()) {
                    span = Some(s);
                }
                a.get(k)
                    .and_then(|v| v.as_inline_table())
                    .map(|t| t as &dyn toml_edit::TableLike)
            }
            _ => item.as_table_like(),
        };
        match next {
            Some(t) => table = t,
            None => break,
        }
    }
    span
}

/// The dotted path of the key or value that contains a byte offset.
pub(super) fn key_path_at(root: &toml_edit::Table, offset: usize) -> Option<String> {
    fn walk(t: &dyn toml_edit::TableLike, offset: usize, path: &mut Vec<String>) -> bool {
        for (k, item) in t.iter() {
            let Some((key, _)) = t.get_key_value(k) else {
                continue;
            };
            let in_key = key.span().is_some_and(|s| s.contains(&offset));
            let in_item = item
                .span()
                .is_some_and(|s| s.contains(&offset) || s.end == offset);
            path.push(k.to_string());
            if in_key {
                return true;
            }
            if let Some(sub) = item.as_table_like()
                && walk(sub, offset, path)
            {
                return true;
            }
            if in_item {
                return true;
            }
            path.pop();
        }
        false
    }
    let mut path = Vec::new();
    walk(root, offset, &mut path).then(|| path.join("."))
}
