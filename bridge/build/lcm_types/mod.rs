//! The LCM type compiler of the bridge: reads `bridge/lcm/*.lcm` and writes the Rust struct,
//! the member schema and the codec of every type, so that each type is declared once, in
//! its `.lcm` file.
//!
//! It takes the subset of the LCM type language the project uses, and refuses the rest
//! with the file and line: one optional `package`, structs, constants of the primitive
//! types (comma lists allowed), members of primitive or struct type with at most one array
//! dimension, constant or variable. A variable dimension names an earlier `int32_t`
//! member of the same struct, which then is not a field of the Rust struct: its value is
//! the length of the arrays it sizes, written on encode, and those arrays must have equal
//! lengths.
//!
//! Documentation comes from the comments: the `//` lines directly above a declaration
//! (no blank line between) document it and the declarations that follow it without a blank
//! line or a comment of their own; a `//` comment on the declaration's own line is added
//! to that declaration alone. Every struct, member and constant must have one.
//!
//! Rust names: `candidate_t` becomes `Candidate` (the `_t` or `_lcmt` suffix dropped, the
//! rest in camel case); members and constants keep their names.
//!
//! `parse` turns a file into [`Struct`]s (the lexer, the declarations, the doc rule);
//! `write` turns them into Rust (the struct, its constants, its schema, its codec).

mod parse;
mod write;

use std::collections::BTreeMap;

pub use parse::parse;
pub use write::generate;

/// An error with the file and line it was found at.
#[derive(Debug)]
pub struct Error(pub String);

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Error {}

type Result<T> = std::result::Result<T, Error>;

/// A primitive type of the LCM type language.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Prim {
    /// `int8_t`
    Int8,
    /// `int16_t`
    Int16,
    /// `int32_t`
    Int32,
    /// `int64_t`
    Int64,
    /// `byte`
    Byte,
    /// `float`
    Float,
    /// `double`
    Double,
    /// `string`
    Str,
    /// `boolean`
    Boolean,
}

impl Prim {
    fn parse(name: &str) -> Option<Self> {
        Some(match name {
            "int8_t" => Self::Int8,
            "int16_t" => Self::Int16,
            "int32_t" => Self::Int32,
            "int64_t" => Self::Int64,
            "byte" => Self::Byte,
            "float" => Self::Float,
            "double" => Self::Double,
            "string" => Self::Str,
            "boolean" => Self::Boolean,
            _ => return None,
        })
    }

    /// The Rust type of one value.
    fn rust(self) -> &'static str {
        match self {
            Self::Int8 => "i8",
            Self::Int16 => "i16",
            Self::Int32 => "i32",
            Self::Int64 => "i64",
            Self::Byte => "u8",
            Self::Float => "f32",
            Self::Double => "f64",
            Self::Str => "String",
            Self::Boolean => "bool",
        }
    }

    /// The `schema::Primitive` variant.
    fn variant(self) -> &'static str {
        match self {
            Self::Int8 => "Int8",
            Self::Int16 => "Int16",
            Self::Int32 => "Int32",
            Self::Int64 => "Int64",
            Self::Byte => "Byte",
            Self::Float => "Float",
            Self::Double => "Double",
            Self::Str => "String",
            Self::Boolean => "Boolean",
        }
    }

    /// Bytes per value on the wire (an empty string's for `string`).
    fn wire_len(self) -> usize {
        match self {
            Self::Int8 | Self::Byte | Self::Boolean => 1,
            Self::Int16 => 2,
            Self::Int32 | Self::Float => 4,
            Self::Int64 | Self::Double => 8,
            Self::Str => 5,
        }
    }

    /// A number written with `wire::Number` (not a byte, a boolean or a string).
    fn is_number(self) -> bool {
        !matches!(self, Self::Byte | Self::Boolean | Self::Str)
    }
}

/// A member's type as written: a primitive or the name of a struct.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Type {
    /// A primitive.
    Prim(Prim),
    /// A struct, by its name without the package.
    Struct(String),
}

/// An array dimension.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Dim {
    /// A constant size (its digits).
    Const(String),
    /// A variable size: the name of the length member.
    Var(String),
}

/// One member of a struct.
#[derive(Debug, Clone)]
pub struct Member {
    /// Its name.
    pub name: String,
    /// Its type.
    pub ty: Type,
    /// Its dimensions (none or one).
    pub dims: Vec<Dim>,
    /// Its documentation.
    pub doc: String,
    /// The line it starts on.
    pub line: usize,
}

/// One constant of a struct.
#[derive(Debug, Clone)]
pub struct Const {
    /// Its name.
    pub name: String,
    /// Its type (a number).
    pub ty: Prim,
    /// Its value as written.
    pub value: String,
    /// Its documentation.
    pub doc: String,
}

/// One struct of a `.lcm` file.
#[derive(Debug, Clone)]
pub struct Struct {
    /// The package (`None`: none).
    pub package: Option<String>,
    /// The LCM name (`candidate_t`).
    pub name: String,
    /// Its documentation.
    pub doc: String,
    /// The file it came from, as given.
    pub file: String,
    /// Its constants, in order.
    pub consts: Vec<Const>,
    /// Its members, in order.
    pub members: Vec<Member>,
}

impl Struct {
    /// The full LCM type name (`semgeonav.candidate_t`).
    pub fn full_name(&self) -> String {
        match &self.package {
            Some(p) => format!("{p}.{}", self.name),
            None => self.name.clone(),
        }
    }

    /// The Rust type name (`Candidate`).
    pub fn rust_name(&self) -> String {
        rust_type_name(&self.name)
    }

    /// The names of the length members, each with the arrays it sizes.
    fn lengths(&self) -> BTreeMap<&str, Vec<&Member>> {
        let mut out: BTreeMap<&str, Vec<&Member>> = BTreeMap::new();
        for m in &self.members {
            if let Some(Dim::Var(len)) = m.dims.first() {
                out.entry(len.as_str()).or_default().push(m);
            }
        }
        out
    }
}

/// `candidate_t` -> `Candidate`, `rc_command_lcmt` -> `RcCommand`.
pub fn rust_type_name(lcm: &str) -> String {
    let base = lcm
        .strip_suffix("_lcmt")
        .or_else(|| lcm.strip_suffix("_t"))
        .unwrap_or(lcm);
    base.split('_')
        .filter(|w| !w.is_empty())
        .map(|w| {
            let mut c = w.chars();
            match c.next() {
                Some(first) => first.to_uppercase().chain(c).collect::<String>(),
                None => String::new(),
            }
        })
        .collect()
}
