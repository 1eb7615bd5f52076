//! The crate's error type.

/// Everything that can go wrong reading, writing or talking RTDE.
#[derive(Debug, thiserror::Error)]
pub enum RtdeError {
    /// Fewer bytes than the layout needs.
    #[error("{what}: needs {need} bytes, has {have}")]
    Truncated {
        /// What was being read.
        what: &'static str,
        /// Bytes the layout needs.
        need: usize,
        /// Bytes there were.
        have: usize,
    },
    /// A header whose size is below the 3 bytes of the header itself.
    #[error("package size {size} is below the 3-byte header")]
    BadSize {
        /// The size field.
        size: u16,
    },
    /// A package larger than the 16-bit size field can carry.
    #[error("a package of {len} bytes exceeds the 65535 bytes its size field can carry")]
    TooLarge {
        /// The package's length with its header.
        len: usize,
    },
    /// A package type this side never receives.
    #[error("package type {code} ({:?}) is not one the {side} receives", char::from(*code))]
    UnexpectedPackage {
        /// The type byte.
        code: u8,
        /// `"client"` or `"controller"`.
        side: &'static str,
    },
    /// A payload whose length does not fit its package type.
    #[error("{package}: a payload of {len} bytes, expected {expected}")]
    PayloadLength {
        /// The package type's name.
        package: &'static str,
        /// The payload's length.
        len: usize,
        /// What the layout asks for.
        expected: &'static str,
    },
    /// Text that is not UTF-8.
    #[error("{what} is not UTF-8")]
    Utf8 {
        /// Which text.
        what: &'static str,
    },
    /// A type name that is not one of RTDE's.
    #[error("`{name}` is not an RTDE field type")]
    UnknownType {
        /// The name as received.
        name: String,
    },
    /// The controller does not know an output or input field (`NOT_FOUND`).
    #[error("field `{field}` is not known to the controller (NOT_FOUND)")]
    NotFound {
        /// The field's name.
        field: String,
    },
    /// An input field another client already writes (`IN_USE`).
    #[error("input field `{field}` is already written by another client (IN_USE)")]
    InUse {
        /// The field's name.
        field: String,
    },
    /// A setup reply with another number of types than fields asked for.
    #[error("the controller answered {got} types for {asked} fields")]
    TypeCount {
        /// Fields asked for.
        asked: usize,
        /// Types answered.
        got: usize,
    },
    /// A field name RTDE cannot carry (empty, or holding a comma).
    #[error("field name {name:?} is empty or holds a comma")]
    BadName {
        /// The name.
        name: String,
    },
    /// A data package for another recipe than the one being read.
    #[error("a data package of recipe {got}, expected recipe {expected}")]
    Recipe {
        /// The recipe expected.
        expected: u8,
        /// The recipe received.
        got: u8,
    },
    /// A value of another type than its recipe's field, or the wrong number of values.
    #[error("value {index} of the recipe: {reason}")]
    Value {
        /// The value's position in the recipe.
        index: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// An output frequency that is not finite and positive.
    #[error("output frequency {hz} Hz must be finite and positive")]
    Frequency {
        /// The frequency asked for.
        hz: f64,
    },
    /// The controller refused a request (protocol version, start, pause).
    #[error("the controller refused {what}")]
    Refused {
        /// What was refused.
        what: &'static str,
    },
    /// A call made in the wrong state (data before setup, a second output setup while
    /// started, ...).
    #[error("{0}")]
    State(&'static str),
    /// The dashboard server did not do a command.
    #[error("dashboard: `{command}` answered `{reply}`")]
    Dashboard {
        /// The command line sent.
        command: String,
        /// The reply line.
        reply: String,
    },
    /// The connection failed or closed.
    #[error("RTDE connection: {0}")]
    Io(#[from] std::io::Error),
}

/// The crate's result type.
pub type Result<T> = core::result::Result<T, RtdeError>;
