//! Finds where a value sits in a RON text, so that a validation error found after parsing
//! (a range, a dangling name) still points at `line:column`.
//!
//! The text has already been parsed by `ron`, so this scanner only needs to follow nesting:
//! it records the position of every value under its path (`insert[0].region.lo`,
//! `materials.glass.restitution`), enum variant names and `Some(..)` being transparent.

use std::collections::HashMap;

/// A position in the text: 1-based line and column (in characters).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Position {
    /// Line, from 1.
    pub line: usize,
    /// Column, from 1.
    pub col: usize,
}

/// Where one value of the document starts and ends, and its text when it is a scalar.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Span {
    start: Position,
    /// The position just after the value's last character.
    end: Position,
    /// The text of a scalar value (a number or an identifier such as `NaN`); empty otherwise.
    scalar: String,
    /// Byte offsets of the value in the text.
    bytes: std::ops::Range<usize>,
}

/// One number of a document: where it is and what it says.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NumberAt {
    /// Its path (`insert[0].region.lo[2]`).
    pub path: String,
    /// Its byte offsets in the text.
    pub bytes: std::ops::Range<usize>,
    /// Its text (`1e-5`).
    pub text: String,
}

/// Positions of every value of a RON document, by path.
#[derive(Clone, Debug, Default)]
pub struct Locator {
    spans: HashMap<String, Span>,
}

impl Locator {
    /// Indexes `text` (a document `ron` accepted; on anything else the index is partial).
    pub fn new(text: &str) -> Self {
        let mut s = Scanner {
            chars: text.chars().collect(),
            at: 0,
            byte: 0,
            line: 1,
            col: 1,
            out: HashMap::new(),
        };
        s.value(String::new());
        Self { spans: s.out }
    }

    /// Where the value at `path` starts; for a path that is not in the document, the nearest
    /// enclosing value that is.
    pub fn find(&self, path: &str) -> Option<Position> {
        let mut p = path;
        loop {
            if let Some(span) = self.spans.get(p) {
                return Some(span.start);
            }
            let cut = p.rfind(['.', '['])?;
            p = &p[..cut];
        }
    }
}

impl Locator {
    /// The byte offsets of the value at `path`, when it is in the document.
    pub fn bytes(&self, path: &str) -> Option<std::ops::Range<usize>> {
        self.spans.get(path).map(|s| s.bytes.clone())
    }

    /// The path of the first value that starts at or after `pos` (the deepest of those that
    /// start there): what a parser error at `pos` is about.
    pub fn path_at(&self, pos: Position) -> Option<&str> {
        self.spans
            .iter()
            .filter(|(_, s)| key(s.start) >= key(pos))
            .min_by_key(|(path, s)| (key(s.start), usize::MAX - path.len()))
            .map(|(path, _)| path.as_str())
    }

    /// Every number of the document (a scalar that starts with a digit, a sign or a point),
    /// in document order: what a fuzz test mutates one at a time.
    pub fn numbers(&self) -> Vec<NumberAt> {
        let mut out: Vec<NumberAt> = self
            .spans
            .iter()
            .filter(|(_, s)| {
                s.scalar
                    .starts_with(|c: char| c.is_ascii_digit() || matches!(c, '-' | '+' | '.'))
            })
            .map(|(path, s)| NumberAt {
                path: path.clone(),
                bytes: s.bytes.clone(),
                text: s.scalar.clone(),
            })
            .collect();
        out.sort_by_key(|n| n.bytes.start);
        out
    }

    /// The path of the deepest value whose text holds `pos` (a parser error inside a value,
    /// such as the `.5` of `2000.5` where an integer is read), with the value's text when it
    /// is a scalar.
    pub fn path_within(&self, pos: Position) -> Option<(&str, &str)> {
        self.spans
            .iter()
            .filter(|(_, s)| key(s.start) <= key(pos) && key(pos) < key(s.end))
            .max_by_key(|(path, s)| (key(s.start), path.len()))
            .map(|(path, s)| (path.as_str(), s.scalar.as_str()))
    }
}

/// The first position at or after `pos` in `text` that is not whitespace.
pub fn skip_blanks(text: &str, pos: Position) -> Position {
    let (mut line, mut col) = (1, 1);
    let mut found = false;
    for c in text.chars() {
        if !found && key(Position { line, col }) >= key(pos) {
            found = true;
        }
        if found && !c.is_whitespace() {
            break;
        }
        if c == '\n' {
            line += 1;
            col = 1;
        } else {
            col += 1;
        }
    }
    Position { line, col }
}

fn key(p: Position) -> (usize, usize) {
    (p.line, p.col)
}

struct Scanner {
    chars: Vec<char>,
    at: usize,
    /// The byte offset of `at`.
    byte: usize,
    line: usize,
    col: usize,
    out: HashMap<String, Span>,
}

fn join(path: &str, field: &str) -> String {
    if path.is_empty() {
        field.to_owned()
    } else {
        format!("{path}.{field}")
    }
}

impl Scanner {
    fn peek(&self) -> Option<char> {
        self.chars.get(self.at).copied()
    }

    fn peek_at(&self, k: usize) -> Option<char> {
        self.chars.get(self.at + k).copied()
    }

    fn bump(&mut self) -> Option<char> {
        let c = self.peek()?;
        self.at += 1;
        self.byte += c.len_utf8();
        if c == '\n' {
            self.line += 1;
            self.col = 1;
        } else {
            self.col += 1;
        }
        Some(c)
    }

    fn pos(&self) -> Position {
        Position {
            line: self.line,
            col: self.col,
        }
    }

    fn skip_space(&mut self) {
        loop {
            match (self.peek(), self.peek_at(1)) {
                (Some(c), _) if c.is_whitespace() => {
                    self.bump();
                }
                (Some('/'), Some('/')) => {
                    while self.peek().is_some_and(|c| c != '\n') {
                        self.bump();
                    }
                }
                (Some('/'), Some('*')) => {
                    let mut depth = 0usize;
                    while let Some(c) = self.peek() {
                        if c == '/' && self.peek_at(1) == Some('*') {
                            depth += 1;
                            self.bump();
                        } else if c == '*' && self.peek_at(1) == Some('/') {
                            depth -= 1;
                            self.bump();
                            if depth == 0 {
                                self.bump();
                                break;
                            }
                        }
                        self.bump();
                    }
                }
                _ => return,
            }
        }
    }

    fn ident(&mut self) -> String {
        let mut s = String::new();
        while let Some(c) = self.peek().filter(|c| c.is_alphanumeric() || *c == '_') {
            s.push(c);
            self.bump();
        }
        s
    }

    fn string(&mut self) -> String {
        let mut s = String::new();
        if self.peek() == Some('r') {
            self.bump();
            let mut hashes = 0;
            while self.peek() == Some('#') {
                hashes += 1;
                self.bump();
            }
            self.bump(); // opening quote
            while let Some(c) = self.bump() {
                if c == '"' && (0..hashes).all(|k| self.peek_at(k) == Some('#')) {
                    for _ in 0..hashes {
                        self.bump();
                    }
                    break;
                }
                s.push(c);
            }
            return s;
        }
        self.bump(); // opening quote
        while let Some(c) = self.bump() {
            match c {
                '\\' => {
                    if let Some(e) = self.bump() {
                        s.push(e);
                    }
                }
                '"' => break,
                _ => s.push(c),
            }
        }
        s
    }

    /// One value at `path`; always consumes at least one character when any is left, so that
    /// the lists and maps that call it end on any input, however malformed.
    fn value(&mut self, path: String) {
        self.skip_space();
        let before = self.at;
        self.value_here(path);
        if self.at == before && self.peek().is_some() {
            self.bump();
        }
    }

    /// [`Scanner::value`] without the progress guarantee.
    fn value_here(&mut self, path: String) {
        let start = self.pos();
        let from = self.at;
        let from_byte = self.byte;
        self.value_body(&path);
        let scalar = self.chars[from..self.at.min(self.chars.len())]
            .iter()
            .collect::<String>();
        let scalar = if scalar.starts_with(['(', '[', '{', '"', '\'']) || scalar.contains('(') {
            String::new()
        } else {
            scalar.trim().to_owned()
        };
        let end = self.pos();
        // Trailing blanks are not part of the value.
        let trailing: usize = self.chars[from..self.at.min(self.chars.len())]
            .iter()
            .rev()
            .take_while(|c| c.is_whitespace())
            .map(|c| c.len_utf8())
            .sum();
        self.out.entry(path).or_insert(Span {
            start,
            end,
            scalar,
            bytes: from_byte..self.byte - trailing,
        });
    }

    /// The value at the cursor, its nested values indexed under `path`.
    fn value_body(&mut self, path: &str) {
        match self.peek() {
            Some('(') => self.parens(path),
            Some('[') => self.list(path),
            Some('{') => self.map(path),
            Some('"') => {
                self.string();
            }
            Some('r') if matches!(self.peek_at(1), Some('"') | Some('#')) => {
                self.string();
            }
            Some('\'') => self.char_literal(),
            Some(c) if c.is_alphabetic() || c == '_' => {
                let name = self.ident();
                self.skip_space();
                if self.peek() == Some('(') && name == "Some" {
                    // `Some(x)`: `x` answers for the path itself, so that the fields of
                    // `Some(Wiggle(period: 0))` are `path.period`.
                    self.bump();
                    self.value(path.to_owned());
                    self.skip_space();
                    if self.peek() == Some(')') {
                        self.bump();
                    }
                } else if self.peek() == Some('(') {
                    // A struct name or an enum variant: transparent.
                    self.parens(path);
                }
            }
            Some(_) => {
                // A number or another scalar: up to the next delimiter.
                while let Some(c) = self.peek() {
                    if matches!(c, ',' | ')' | ']' | '}') || c.is_whitespace() {
                        break;
                    }
                    self.bump();
                }
            }
            None => {}
        }
    }

    /// `[ ... ]`: elements indexed `path[k]`.
    fn list(&mut self, path: &str) {
        self.bump();
        let mut k = 0;
        loop {
            self.skip_space();
            match self.peek() {
                Some(']') | None => {
                    self.bump();
                    break;
                }
                Some(',') => {
                    self.bump();
                }
                _ => {
                    self.value(format!("{path}[{k}]"));
                    k += 1;
                }
            }
        }
    }

    /// `{ ... }`: entries indexed `path.key`, by a string key or by a key's text.
    fn map(&mut self, path: &str) {
        self.bump();
        loop {
            self.skip_space();
            let key = match self.peek() {
                Some('}') | None => {
                    self.bump();
                    break;
                }
                Some(',') => {
                    self.bump();
                    continue;
                }
                Some('"') => self.string(),
                _ => {
                    let key = self.ident();
                    if key.is_empty() {
                        self.bump();
                        continue;
                    }
                    key
                }
            };
            self.skip_space();
            if self.peek() == Some(':') {
                self.bump();
            }
            self.value(join(path, &key));
        }
    }

    /// `'c'`: a character literal, escapes included.
    fn char_literal(&mut self) {
        self.bump();
        while let Some(c) = self.bump() {
            if c == '\\' {
                self.bump();
            } else if c == '\'' {
                break;
            }
        }
    }

    /// `( ... )`: named fields (`name: value`) or positional elements (`path[k]`; a single
    /// element also answers for the path itself, so `Some(x)` is transparent).
    fn parens(&mut self, path: &str) {
        self.bump();
        let mut k = 0;
        loop {
            self.skip_space();
            match self.peek() {
                Some(')') | None => {
                    self.bump();
                    return;
                }
                Some(',') => {
                    self.bump();
                }
                Some(c) if c.is_alphabetic() || c == '_' => {
                    // `name: value`, or a positional value that starts with an identifier.
                    let save = (self.at, self.byte, self.line, self.col);
                    let name = self.ident();
                    self.skip_space();
                    if self.peek() == Some(':') {
                        self.bump();
                        self.value(join(path, &name));
                    } else {
                        (self.at, self.byte, self.line, self.col) = save;
                        self.value(format!("{path}[{k}]"));
                        k += 1;
                    }
                }
                _ => {
                    self.value(format!("{path}[{k}]"));
                    k += 1;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = r#"Scenario(
    name: "a", // comment
    materials: { "glass": (density: 2500.0, restitution: 1.5) },
    /* block */ walls: [
        Plane(id: "floor", point: (0, 0, 0)),
        Cylinder(id: "drum", radius: -1.0),
    ],
    insert: [Pack(region: Box(lo: (0, 0, 0), hi: (1, 1, 1)), count: Some(10))],
)"#;

    #[test]
    fn finds_nested_values() {
        let l = Locator::new(TEXT);
        let at = |p: &str| l.find(p).map(|p| (p.line, p.col));
        assert_eq!(at("name"), Some((2, 11)));
        assert_eq!(at("materials.glass.restitution"), Some((3, 58)));
        assert_eq!(at("walls[1].radius"), Some((6, 38)));
        assert_eq!(at("walls[0].point[2]"), Some((5, 42)));
        assert_eq!(at("insert[0].region.hi"), Some((8, 50)));
        assert_eq!(at("insert[0].count"), Some((8, 74)), "inside `Some`");
        // Missing keys fall back to the enclosing value.
        assert_eq!(at("walls[1].inside"), Some((6, 9)));
    }
}
