//! The registry of diagnostic codes. Each code has a title and a long explanation in
//! `docs/errors/CODE.md` (shown by `ergc explain CODE`); a test checks the two agree.

use serde::Serialize;

macro_rules! codes {
    ($($code:ident => $title:literal,)*) => {
        /// A stable diagnostic code: E01xx syntax, E02xx names and types, E03xx the STL
        /// fragment and time windows, E04xx geometry and plants, E05xx run time, E06xx trace
        /// files, E07xx sweep shards; W-codes are warnings.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Code {
            $(
                #[doc = $title]
                $code,
            )*
        }

        impl Code {
            /// Every code, in order.
            pub const ALL: &'static [Code] = &[$(Code::$code),*];

            /// The code as written (`E0101`).
            pub fn as_str(self) -> &'static str {
                match self { $(Code::$code => stringify!($code),)* }
            }

            /// A short title.
            pub fn title(self) -> &'static str {
                match self { $(Code::$code => $title,)* }
            }

            /// The long explanation (Markdown), from `docs/errors/`.
            pub fn explanation(self) -> &'static str {
                match self { $(Code::$code => include_str!(concat!("../../../../docs/errors/", stringify!($code), ".md")),)* }
            }
        }
    };
}

codes! {
    E0101 => "syntax error",
    E0102 => "number literal out of range",
    E0103 => "nesting too deep",
    E0104 => "input is not UTF-8 text",
    E0105 => "input file cannot be used",
    E0106 => "run outputs not written",
    E0107 => "cannot write to standard output",
    E0201 => "unknown name",
    E0202 => "name defined twice",
    E0203 => "definition used before it exists, or cyclic",
    E0204 => "missing or repeated item",
    E0205 => "value of the wrong shape",
    E0206 => "unknown key",
    E0207 => "missing key",
    E0208 => "key written twice",
    E0209 => "unknown word",
    E0210 => "comparison is not affine",
    E0211 => "dimension mismatch",
    E0212 => "name of the wrong kind",
    E0213 => "arithmetic does not give a finite number",
    E0214 => "region predicate without a position",
    E0215 => "signal declared in a mission",
    E0216 => "override names no param",
    E0301 => "disjunction in a mission spec",
    E0302 => "negation of a non-predicate in a mission spec",
    E0303 => "nested temporal operator in a mission spec",
    E0304 => "implication in a mission spec",
    E0305 => "state formula where a task is needed",
    E0306 => "invalid time interval",
    E0307 => "task window ends after the horizon",
    E0308 => "unbounded temporal operator in a mission spec",
    E0309 => "deadline outside its window",
    E0310 => "`false` in a task",
    E0311 => "no funnel exists: ψ does not hold with margin where the funnel cannot rise",
    E0312 => "tasks active at the same time have no common point",
    E0313 => "past-time or sample-step operator in a mission spec",
    E0314 => "predicate without a barrier function in a mission spec",
    E0315 => "no route from the start reaches a task's region",
    E0401 => "radius not positive",
    E0402 => "box corners out of order",
    E0403 => "polygon not convex",
    E0404 => "start inside an obstacle",
    E0405 => "plant not controllable",
    E0406 => "closed loop not stable",
    E0407 => "matrix sizes do not fit",
    E0408 => "parameter out of range",
    E0409 => "governor QP would not be convex",
    E0410 => "LQR has no stabilising solution",
    E0411 => "plant cannot hold its output at rest",
    E0412 => "not a mission: no plant",
    E0413 => "HOCBF baseline does not support this plant",
    E0414 => "run too large to start",
    E0415 => "sweep option out of range",
    E0416 => "optimized Lyapunov matrix could not be computed",
    E0420 => "plant cannot be tuned",
    E0422 => "mission does not compile at the tuned parameters",
    E0423 => "tuning gradient could not be computed",
    E0424 => "tuning option out of range",
    E0425 => "tuning run could not be monitored",
    E0426 => "tuning from an unsafe run",
    E0427 => "tuned gains cannot be written into the file",
    E0428 => "tuning needs the identity Lyapunov matrix",
    E0429 => "the tuner's gradient does not match its loss",
    E0501 => "dynamic safety margin negative",
    E0503 => "governor QP not solved",
    E0504 => "non-finite number at run time",
    E0505 => "collision",
    E0506 => "governor inside an obstacle",
    E0507 => "agent input above its bound",
    E0508 => "run diverged",
    E0513 => "quadrotor cannot be flown",
    E0601 => "trace has no samples",
    E0602 => "trace has no time column",
    E0603 => "trace lacks a signal",
    E0604 => "trace column repeated",
    E0605 => "trace row with the wrong number of cells",
    E0606 => "trace cell is not a number",
    E0607 => "trace number not finite",
    E0608 => "trace time does not increase",
    E0609 => "predicate value out of reach",
    E0610 => "unbounded future operator in --follow",
    E0611 => "trace line too long",
    E0612 => "followed trace truncated or replaced",
    E0701 => "not a shard of a sweep",
    E0702 => "shards of different sweeps",
    E0703 => "sweep shard missing",
    E0704 => "sweep shard given twice",
    E0705 => "no Slurm array task to take the shard from",
    W0201 => "unused region",
    W0301 => "non-concave predicate in a task",
    W0311 => "funnel relies on slack",
    W0412 => "start outside a HOCBF safe set",
    W0413 => "HOCBF baseline without an input bound",
    W0420 => "tuning stopped before its last iteration",
    W0421 => "tuning raised the loss",
    W0422 => "tuning lost safety or satisfaction",
    W0423 => "the loss was still falling when tuning stopped",
    W0424 => "the tuned gains need much more input",
    W0425 => "the tuned mission, compiled afresh, is not verified",
    W0429 => "tuning followed a gradient that does not match its loss",
    W0501 => "retired: step too large for the discrete-time DSM guarantee",
    W0502 => "task relaxed: slack used",
    W0503 => "governor step shortened",
    W0504 => "governor stalled",
}

/// Codes that were renamed so that the letter matches the severity: `(old, new)`. `ergc explain`
/// takes the old spelling and explains the new code.
pub const RENAMED: &[(&str, Code)] = &[("E0502", Code::W0502)];

impl Code {
    /// The code that `s` names, also through an old spelling in [`RENAMED`]: `(code, renamed)`.
    pub fn lookup(s: &str) -> Option<(Code, bool)> {
        if let Ok(c) = s.parse::<Code>() {
            return Some((c, false));
        }
        let upper = s.trim().to_ascii_uppercase();
        RENAMED.iter().find(|(old, _)| *old == upper).map(|(_, c)| (*c, true))
    }

    /// The severity the code's letter names: a W-code is a warning, an E-code an error, in every
    /// output (text, JSON, the language server).
    pub fn severity(self) -> super::Severity {
        if self.as_str().starts_with('W') {
            super::Severity::Warning
        } else {
            super::Severity::Error
        }
    }
}

impl Serialize for Code {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

impl std::fmt::Display for Code {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Code {
    type Err = ();
    fn from_str(s: &str) -> Result<Self, ()> {
        let upper = s.trim().to_ascii_uppercase();
        Code::ALL.iter().copied().find(|c| c.as_str() == upper).ok_or(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every code has a doc whose first line names it, and every doc belongs to a code.
    #[test]
    fn every_code_has_a_doc_and_every_doc_a_code() {
        for code in Code::ALL {
            let doc = code.explanation();
            let first = doc.lines().next().unwrap_or("");
            assert!(first.starts_with(&format!("# {code}")), "docs/errors/{code}.md must start with `# {code}`");
            assert!(doc.len() > 200, "docs/errors/{code}.md is too thin to explain anything");
        }
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/errors");
        for entry in std::fs::read_dir(dir).unwrap() {
            let name = entry.unwrap().file_name().into_string().unwrap();
            if let Some(stem) = name.strip_suffix(".md") {
                if stem != "README" {
                    assert!(stem.parse::<Code>().is_ok(), "docs/errors/{name} has no code in the registry");
                }
            }
        }
    }
}
