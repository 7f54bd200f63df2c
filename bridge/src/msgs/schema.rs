//! Member descriptions of the LCM types and `lcm-gen`'s fingerprint algorithm over them.
//!
//! A fingerprint is what every LCM message starts with: 8 big-endian bytes that identify the
//! layout of the type. `lcm-gen` computes it in two steps:
//!
//! 1. the *base hash* of a struct (`lcm_struct_hash` in `lcmgen.c`): starting from
//!    `0x12345678`, for each member in declaration order hash its name, then its type name if
//!    the type is primitive (nested types' names are left out so that renaming a type keeps
//!    its fingerprint), then the number of array dimensions and, per dimension, its mode
//!    (0 = constant size, 1 = variable size) and its size string (the digits, or the name of
//!    the length member). Constants are not hashed.
//! 2. the *recursive hash* (`_get_hash_recursive` in the generated code): the base hash plus
//!    the recursive hashes of the nested struct members (one term per member; a type already
//!    on the path from the root counts 0), then rotated left by one bit. The packed
//!    fingerprint of a message is the recursive hash of its type.
//!
//! Everything here is a `const fn`, so the fingerprints are computed at compile time.

/// An LCM primitive type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Primitive {
    /// `int8_t`
    Int8,
    /// `int16_t`
    Int16,
    /// `int32_t`
    Int32,
    /// `int64_t`
    Int64,
    /// `byte` (unsigned 8 bits)
    Byte,
    /// `float` (IEEE 754 binary32)
    Float,
    /// `double` (IEEE 754 binary64)
    Double,
    /// `string` (int32 length including the NUL, the UTF-8 bytes, NUL)
    String,
    /// `boolean` (int8 0 or 1)
    Boolean,
}

impl Primitive {
    /// The type's name in `.lcm` files (what `lcm-gen` hashes).
    pub const fn lcm_name(self) -> &'static str {
        match self {
            Self::Int8 => "int8_t",
            Self::Int16 => "int16_t",
            Self::Int32 => "int32_t",
            Self::Int64 => "int64_t",
            Self::Byte => "byte",
            Self::Float => "float",
            Self::Double => "double",
            Self::String => "string",
            Self::Boolean => "boolean",
        }
    }

    /// The fewest bytes one value takes on the wire (an empty string takes 5).
    pub const fn min_wire_len(self) -> usize {
        match self {
            Self::Int8 | Self::Byte | Self::Boolean => 1,
            Self::Int16 => 2,
            Self::Int32 | Self::Float => 4,
            Self::Int64 | Self::Double => 8,
            Self::String => 5,
        }
    }
}

/// The type of a struct member: a primitive or a nested LCM struct.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MemberType {
    /// A primitive type.
    Primitive(Primitive),
    /// A nested struct, encoded inline without its fingerprint.
    Struct(&'static Schema),
}

/// One array dimension of a member.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dim {
    /// A constant size, as written in the `.lcm` file (decimal digits).
    Const(&'static str),
    /// A variable size: the name of the previously declared length member.
    Var(&'static str),
}

impl Dim {
    /// `lcm-gen`'s `lcm_array_mode_t`: `LCM_CONST` = 0, `LCM_VAR` = 1.
    pub const fn mode(self) -> u8 {
        match self {
            Self::Const(_) => 0,
            Self::Var(_) => 1,
        }
    }

    /// The size string that is hashed.
    pub const fn size(self) -> &'static str {
        match self {
            Self::Const(s) | Self::Var(s) => s,
        }
    }
}

/// One member (not constant) of an LCM struct.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Member {
    /// The member's name in the `.lcm` file.
    pub name: &'static str,
    /// Its type.
    pub ty: MemberType,
    /// Its array dimensions, outermost first (empty for a scalar).
    pub dims: &'static [Dim],
    /// Its documentation, from the comments of its `.lcm` file (not hashed).
    pub doc: &'static str,
}

impl Member {
    /// A scalar member of primitive type.
    pub const fn scalar(name: &'static str, ty: Primitive) -> Self {
        Self {
            name,
            ty: MemberType::Primitive(ty),
            dims: &[],
            doc: "",
        }
    }

    /// An array member (`dims` outermost first).
    pub const fn array(name: &'static str, ty: MemberType, dims: &'static [Dim]) -> Self {
        Self {
            name,
            ty,
            dims,
            doc: "",
        }
    }

    /// A scalar member of a nested struct type.
    pub const fn nested(name: &'static str, ty: &'static Schema) -> Self {
        Self {
            name,
            ty: MemberType::Struct(ty),
            dims: &[],
            doc: "",
        }
    }
}

/// The members of an LCM struct, in declaration order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Schema {
    /// The full type name, for example `"semgeonav.depth_image_t"`.
    pub type_name: &'static str,
    /// The members, constants excluded.
    pub members: &'static [Member],
}

/// `lcm-gen`'s `hash_update`: `v = ((v << 8) ^ (v >> 55)) + c` on a signed 64-bit `v`
/// (so `>>` sign-extends) and a signed `char` `c`, wrapping on overflow.
pub const fn hash_update(v: i64, c: i8) -> i64 {
    ((v << 8) ^ (v >> 55)).wrapping_add(c as i64)
}

/// `lcm-gen`'s `hash_string_update`: the length (as a `char`), then every byte.
pub const fn hash_string_update(mut v: i64, s: &str) -> i64 {
    let bytes = s.as_bytes();
    // C passes `strlen(s)` to a `char` parameter: it keeps the low 8 bits, signed.
    v = hash_update(v, bytes.len() as u8 as i8);
    let mut i = 0;
    while i < bytes.len() {
        v = hash_update(v, bytes[i] as i8);
        i += 1;
    }
    v
}

/// `lcm-gen`'s `lcm_struct_hash`: the base hash of a struct, nested types excluded.
pub const fn base_hash(schema: &Schema) -> u64 {
    let mut v: i64 = 0x1234_5678;
    let mut i = 0;
    while i < schema.members.len() {
        let m = &schema.members[i];
        v = hash_string_update(v, m.name);
        if let MemberType::Primitive(p) = m.ty {
            v = hash_string_update(v, p.lcm_name());
        }
        v = hash_update(v, m.dims.len() as u8 as i8);
        let mut j = 0;
        while j < m.dims.len() {
            v = hash_update(v, m.dims[j].mode() as i8);
            v = hash_string_update(v, m.dims[j].size());
            j += 1;
        }
        i += 1;
    }
    v as u64
}

/// The chain of types from the root of a recursive hash down to the current one.
struct Parents<'a> {
    schema: &'a Schema,
    up: Option<&'a Parents<'a>>,
}

const fn str_eq(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

const fn hash_recursive(schema: &Schema, parents: Option<&Parents<'_>>) -> u64 {
    let mut p = parents;
    while let Some(node) = p {
        if str_eq(node.schema.type_name, schema.type_name) {
            return 0;
        }
        p = node.up;
    }
    let here = Parents {
        schema,
        up: parents,
    };
    let mut hash = base_hash(schema);
    let mut i = 0;
    while i < schema.members.len() {
        if let MemberType::Struct(nested) = schema.members[i].ty {
            hash = hash.wrapping_add(hash_recursive(nested, Some(&here)));
        }
        i += 1;
    }
    hash.rotate_left(1)
}

/// The packed fingerprint of a type: its recursive hash (what `lcm-gen`'s
/// `_get_packed_fingerprint` packs big-endian in front of every message).
pub const fn packed_fingerprint(schema: &Schema) -> u64 {
    hash_recursive(schema, None)
}

const fn parse_decimal(s: &str) -> usize {
    let bytes = s.as_bytes();
    let mut n: usize = 0;
    let mut i = 0;
    while i < bytes.len() {
        // Only digits reach here for well-formed schemas; anything else counts as 0.
        let d = bytes[i].wrapping_sub(b'0');
        if d < 10 {
            n = n.saturating_mul(10).saturating_add(d as usize);
        }
        i += 1;
    }
    n
}

/// The fewest bytes a body of this type can take on the wire (variable-size arrays empty,
/// strings empty). Decoders use it to bound a length field by the bytes left.
pub const fn min_body_len(schema: &Schema) -> usize {
    let mut total: usize = 0;
    let mut i = 0;
    while i < schema.members.len() {
        let m = &schema.members[i];
        // Elements that are always present: the product of the constant dimensions, or 0
        // when any dimension is variable.
        let mut count: usize = 1;
        let mut j = 0;
        while j < m.dims.len() {
            count = match m.dims[j] {
                Dim::Const(s) => count.saturating_mul(parse_decimal(s)),
                Dim::Var(_) => 0,
            };
            j += 1;
        }
        let elem = match m.ty {
            MemberType::Primitive(p) => p.min_wire_len(),
            MemberType::Struct(s) => min_body_len(s),
        };
        total = total.saturating_add(count.saturating_mul(elem));
        i += 1;
    }
    total
}
