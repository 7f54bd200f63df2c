//! Reading `.lcm` files: tokens, comments, structs.

use std::collections::BTreeMap;

use super::{Const, Dim, Error, Member, Prim, Result, Struct, Type};

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Word(String),
    Punct(char),
}

#[derive(Debug, Clone)]
struct Token {
    tok: Tok,
    line: usize,
}

/// A `//` comment: its line, its text, and whether it stands alone on its line.
#[derive(Debug, Clone)]
struct Comment {
    line: usize,
    text: String,
    alone: bool,
}

fn lex(file: &str, text: &str) -> Result<(Vec<Token>, Vec<Comment>)> {
    let mut tokens = Vec::new();
    let mut comments = Vec::new();
    let mut in_block = false;
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let mut rest = raw;
        let mut seen_code = false;
        while !rest.is_empty() {
            if in_block {
                match rest.find("*/") {
                    Some(end) => {
                        rest = &rest[end + 2..];
                        in_block = false;
                    }
                    None => rest = "",
                }
                continue;
            }
            let trimmed = rest.trim_start();
            if trimmed.is_empty() {
                break;
            }
            if let Some(c) = trimmed.strip_prefix("//") {
                comments.push(Comment {
                    line,
                    text: c.strip_prefix(' ').unwrap_or(c).trim_end().to_owned(),
                    alone: !seen_code,
                });
                break;
            }
            if let Some(c) = trimmed.strip_prefix("/*") {
                rest = c;
                in_block = true;
                continue;
            }
            seen_code = true;
            let mut chars = trimmed.char_indices();
            let Some((_, first)) = chars.next() else {
                break;
            };
            if first.is_ascii_alphanumeric() || first == '_' || first == '-' || first == '.' {
                let end = trimmed
                    .char_indices()
                    .skip(1)
                    .find(|(_, c)| !(c.is_ascii_alphanumeric() || *c == '_' || *c == '.'))
                    .map_or(trimmed.len(), |(i, _)| i);
                tokens.push(Token {
                    tok: Tok::Word(trimmed[..end].to_owned()),
                    line,
                });
                rest = &trimmed[end..];
            } else if "{}[];=,".contains(first) {
                tokens.push(Token {
                    tok: Tok::Punct(first),
                    line,
                });
                rest = &trimmed[first.len_utf8()..];
            } else {
                return Err(Error(format!(
                    "{file}:{line}: unexpected character {first:?}"
                )));
            }
        }
    }
    if in_block {
        return Err(Error(format!("{file}: a /* comment is not closed")));
    }
    Ok((tokens, comments))
}

struct Parser<'a> {
    file: &'a str,
    tokens: Vec<Token>,
    at: usize,
    comments: Vec<Comment>,
}

impl Parser<'_> {
    fn line(&self) -> usize {
        self.tokens
            .get(self.at)
            .or_else(|| self.tokens.last())
            .map_or(0, |t| t.line)
    }

    fn err(&self, what: &str) -> Error {
        Error(format!("{}:{}: {what}", self.file, self.line()))
    }

    fn peek(&self) -> Option<&Tok> {
        self.tokens.get(self.at).map(|t| &t.tok)
    }

    fn word(&mut self, what: &str) -> Result<String> {
        match self.tokens.get(self.at) {
            Some(Token {
                tok: Tok::Word(w), ..
            }) => {
                self.at += 1;
                Ok(w.clone())
            }
            _ => Err(self.err(&format!("expected {what}"))),
        }
    }

    fn punct(&mut self, c: char) -> Result<()> {
        match self.peek() {
            Some(Tok::Punct(p)) if *p == c => {
                self.at += 1;
                Ok(())
            }
            _ => Err(self.err(&format!("expected '{c}'"))),
        }
    }

    fn eat(&mut self, c: char) -> bool {
        if matches!(self.peek(), Some(Tok::Punct(p)) if *p == c) {
            self.at += 1;
            true
        } else {
            false
        }
    }

    /// The comment lines directly above `line`, oldest first, joined.
    fn above(&self, line: usize) -> String {
        let mut lines = Vec::new();
        let mut want = line;
        while want > 1 {
            want -= 1;
            match self.comments.iter().find(|c| c.line == want && c.alone) {
                Some(c) => lines.push(c.text.clone()),
                None => break,
            }
        }
        lines.reverse();
        lines.join("\n")
    }

    /// The comment on `line` after code.
    fn trailing(&self, line: usize) -> Option<String> {
        self.comments
            .iter()
            .find(|c| c.line == line && !c.alone)
            .map(|c| c.text.clone())
    }

    fn parse(mut self) -> Result<Vec<Struct>> {
        let mut package = None;
        let mut structs = Vec::new();
        while let Some(tok) = self.peek().cloned() {
            match tok {
                Tok::Word(w) if w == "package" => {
                    self.at += 1;
                    package = Some(self.word("a package name")?);
                    self.punct(';')?;
                }
                Tok::Word(w) if w == "struct" => {
                    let line = self.line();
                    self.at += 1;
                    let s = self.parse_struct(package.clone(), line)?;
                    structs.push(s);
                }
                _ => return Err(self.err("expected 'package' or 'struct'")),
            }
        }
        Ok(structs)
    }

    fn parse_struct(&mut self, package: Option<String>, line: usize) -> Result<Struct> {
        let name = self.word("a struct name")?;
        let doc = self.above(line);
        if doc.is_empty() {
            return Err(Error(format!(
                "{}:{line}: struct {name} has no comment above it",
                self.file
            )));
        }
        self.punct('{')?;
        let mut s = Struct {
            package,
            name,
            doc,
            file: self.file.to_owned(),
            consts: Vec::new(),
            members: Vec::new(),
        };
        // The documentation of the group the last declaration belongs to, and its last line.
        let mut group: Option<(String, usize)> = None;
        loop {
            if self.eat('}') {
                break;
            }
            let first = self.line();
            let above = self.above(first);
            let group_doc = if !above.is_empty() {
                above
            } else {
                match &group {
                    Some((doc, last)) if *last + 1 == first => doc.clone(),
                    _ => String::new(),
                }
            };
            let decls = self.parse_declaration(&s)?;
            let last = self.tokens.get(self.at - 1).map_or(first, |t| t.line);
            let doc = match self.trailing(last) {
                Some(t) if group_doc.is_empty() => t,
                Some(t) => format!("{group_doc}\n\n{t}"),
                None => group_doc.clone(),
            };
            if doc.is_empty() && matches!(decls, Decl::Consts(_)) {
                return Err(Error(format!(
                    "{}:{first}: {} of {} has no comment (above it or on its line)",
                    self.file,
                    decls.name(),
                    s.name
                )));
            }
            group = Some((group_doc, last));
            match decls {
                Decl::Consts(cs) => s.consts.extend(cs.into_iter().map(|mut c| {
                    c.doc = doc.clone();
                    c
                })),
                Decl::Member(mut m) => {
                    m.doc = doc;
                    m.line = first;
                    s.members.push(m);
                }
            }
        }
        // A length member is no field of the Rust struct: it is said by the arrays it sizes,
        // whatever group it stands in. Every other member needs its own words.
        let lengths: BTreeMap<String, Vec<String>> = s
            .lengths()
            .into_iter()
            .map(|(len, arrays)| {
                let names = arrays.iter().map(|m| format!("`{}`", m.name)).collect();
                (len.to_owned(), names)
            })
            .collect();
        for m in &mut s.members {
            if let Some(arrays) = lengths.get(&m.name) {
                m.doc = format!("The length of {}.", arrays.join(", "));
            } else if m.doc.is_empty() {
                return Err(Error(format!(
                    "{}:{}: {} of {} has no comment (above it or on its line)",
                    self.file, m.line, m.name, s.name
                )));
            }
        }
        Ok(s)
    }

    fn parse_declaration(&mut self, s: &Struct) -> Result<Decl> {
        let first = self.word("a declaration")?;
        if first == "const" {
            let ty_name = self.word("a constant's type")?;
            let Some(ty) = Prim::parse(&ty_name).filter(|p| p.is_number()) else {
                return Err(self.err(&format!("a constant of type {ty_name} is not supported")));
            };
            let mut consts = Vec::new();
            loop {
                let name = self.word("a constant's name")?;
                self.punct('=')?;
                let value = self.word("a constant's value")?;
                check_value(ty, &value).map_err(|e| self.err(&format!("{name}: {e}")))?;
                consts.push(Const {
                    name,
                    ty,
                    value,
                    doc: String::new(),
                });
                if !self.eat(',') {
                    break;
                }
            }
            self.punct(';')?;
            return Ok(Decl::Consts(consts));
        }
        let ty = match Prim::parse(&first) {
            Some(p) => Type::Prim(p),
            None => {
                let short = first.rsplit('.').next().unwrap_or(&first).to_owned();
                Type::Struct(short)
            }
        };
        let name = self.word("a member name")?;
        let mut dims = Vec::new();
        while self.eat('[') {
            let size = self.word("an array size")?;
            self.punct(']')?;
            if size.bytes().all(|b| b.is_ascii_digit()) {
                dims.push(Dim::Const(size));
            } else {
                let len = s.members.iter().find(|m| m.name == size);
                match len {
                    Some(m) if m.ty == Type::Prim(Prim::Int32) && m.dims.is_empty() => {}
                    Some(_) => {
                        return Err(self.err(&format!(
                            "{name}: the length member {size} must be a scalar int32_t"
                        )));
                    }
                    None => {
                        return Err(self.err(&format!(
                            "{name}: the length member {size} is not declared before it"
                        )));
                    }
                }
                dims.push(Dim::Var(size));
            }
        }
        if dims.len() > 1 {
            return Err(self.err(&format!(
                "{name}: arrays of more than one dimension are not supported"
            )));
        }
        if matches!(dims.first(), Some(Dim::Const(_)))
            && matches!(ty, Type::Prim(Prim::Str) | Type::Struct(_))
        {
            return Err(self.err(&format!(
                "{name}: fixed-size arrays of strings or structs are not supported"
            )));
        }
        if s.members.iter().any(|m| m.name == name) {
            return Err(self.err(&format!("{name} is declared twice")));
        }
        self.punct(';')
            .map_err(|_| self.err("expected ';' (one member per declaration)"))?;
        Ok(Decl::Member(Member {
            name,
            ty,
            dims,
            doc: String::new(),
            line: 0,
        }))
    }
}

enum Decl {
    Consts(Vec<Const>),
    Member(Member),
}

impl Decl {
    fn name(&self) -> String {
        match self {
            Self::Consts(cs) => cs
                .iter()
                .map(|c| c.name.as_str())
                .collect::<Vec<_>>()
                .join(", "),
            Self::Member(m) => m.name.clone(),
        }
    }
}

/// Whether `value` is a literal of `ty`.
fn check_value(ty: Prim, value: &str) -> std::result::Result<(), String> {
    let fits = match ty {
        Prim::Int8 => value.parse::<i8>().is_ok(),
        Prim::Int16 => value.parse::<i16>().is_ok(),
        Prim::Int32 => value.parse::<i32>().is_ok(),
        Prim::Int64 => value.parse::<i64>().is_ok(),
        Prim::Float => value.parse::<f32>().is_ok_and(f32::is_finite),
        Prim::Double => value.parse::<f64>().is_ok_and(f64::is_finite),
        Prim::Byte | Prim::Str | Prim::Boolean => false,
    };
    if fits {
        Ok(())
    } else {
        Err(format!("{value} is not a {}", ty.rust()))
    }
}

/// Reads one `.lcm` file (`file` names it in errors).
pub fn parse(file: &str, text: &str) -> Result<Vec<Struct>> {
    let (tokens, comments) = lex(file, text)?;
    Parser {
        file,
        tokens,
        at: 0,
        comments,
    }
    .parse()
}
