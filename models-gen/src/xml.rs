//! Where URDF elements are: 1-based line numbers from an XML parser that keeps positions.
//!
//! urdf-rs reorders the document before deserialising it, so its errors carry no position;
//! this pass reads the same text once more to name the line of every `<link>` and `<joint>`
//! and to report malformed XML with its line and column.

use crate::error::GenError;
use std::collections::HashMap;

/// The lines of the named elements of one URDF text.
#[derive(Clone, Debug, Default)]
pub struct Lines {
    by_element: HashMap<(String, String), Vec<usize>>,
}

impl Lines {
    /// Reads `text`; malformed XML is an error naming `source`, the line and the column.
    pub fn parse(text: &str, source: &str) -> Result<Self, GenError> {
        let doc = roxmltree::Document::parse(text)
            .map_err(|e| GenError::new(format!("{source}: not well-formed XML: {e}")))?;
        let mut by_element: HashMap<(String, String), Vec<usize>> = HashMap::new();
        for node in doc.descendants().filter(roxmltree::Node::is_element) {
            if let Some(name) = node.attribute("name") {
                let line = doc.text_pos_at(node.range().start).row as usize;
                by_element
                    .entry((node.tag_name().name().to_string(), name.to_string()))
                    .or_default()
                    .push(line);
            }
        }
        Ok(Self { by_element })
    }

    /// The line of the `occurrence`-th (0-based) `<tag name="name">` element.
    pub fn line(&self, tag: &str, name: &str, occurrence: usize) -> Option<usize> {
        self.by_element
            .get(&(tag.to_string(), name.to_string()))
            .and_then(|lines| lines.get(occurrence).copied())
    }

    /// `" (line N)"` for the first `<tag name="name">`, or nothing when it is not found.
    pub fn at(&self, tag: &str, name: &str) -> String {
        self.at_occurrence(tag, name, 0)
    }

    /// [`Self::at`] for the `occurrence`-th such element.
    pub fn at_occurrence(&self, tag: &str, name: &str, occurrence: usize) -> String {
        match self.line(tag, name, occurrence) {
            Some(line) => format!(" (line {line})"),
            None => String::new(),
        }
    }
}
