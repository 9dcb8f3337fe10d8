//! Pretty-printing the AST back to canonical source text.
