//! STUB — being written by the lead.
pub mod ast {
    /// A whole `.mo` file (MLS A.2.1 stored-definition).
    #[derive(Clone, Debug, Default, PartialEq)]
    pub struct StoredDefinition {
        /// `within A.B;` if present, as a dotted name.
        pub within: Option<String>,
        /// Names of the top-level classes, in order.
        pub class_names: Vec<String>,
    }
}
