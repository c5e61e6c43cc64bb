//! A small argument reader shared by the subcommands: `--flag`, `--key value`,
//! `--key=value`, `-o value` and positional arguments, with errors naming the
//! argument, and the two kinds of failure a subcommand reports ([`Failure`]:
//! a usage error exits 2, a runtime failure 1).
//!
//! Hand-written rather than `clap`: the subcommands take a handful of flat
//! options each, and the reader is 100 lines the tests drive directly.

/// Why a subcommand failed: the exit code follows the kind.
#[derive(Debug)]
pub enum Failure {
    /// The command line is wrong (unknown option, missing value or
    /// argument): exit code 2.
    Usage(String),
    /// The command line was right but the work failed (a file that cannot
    /// be read, mapped or solved): exit code 1.
    Runtime(String),
}

impl Failure {
    /// A usage error with the subcommand's usage lines appended.
    pub fn usage(message: impl Into<String>, usage: &str) -> Self {
        Failure::Usage(format!("{}\n{usage}", message.into()))
    }

    /// The message.
    pub fn message(&self) -> &str {
        match self {
            Failure::Usage(m) | Failure::Runtime(m) => m,
        }
    }

    /// The process exit code: 2 for usage errors, 1 for runtime failures.
    pub fn exit_code(&self) -> u8 {
        match self {
            Failure::Usage(_) => 2,
            Failure::Runtime(_) => 1,
        }
    }
}

impl From<String> for Failure {
    fn from(m: String) -> Self {
        Failure::Runtime(m)
    }
}

impl From<&str> for Failure {
    fn from(m: &str) -> Self {
        Failure::Runtime(m.to_string())
    }
}

impl From<selftouch::Error> for Failure {
    fn from(e: selftouch::Error) -> Self {
        Failure::Runtime(e.to_string())
    }
}

/// Whether `raw` asks for help (`--help` or `-h` anywhere).
pub fn wants_help(raw: &[String]) -> bool {
    raw.iter().any(|a| a == "--help" || a == "-h")
}

/// Parsed arguments of one subcommand.
pub struct Args {
    positional: Vec<String>,
    options: Vec<(String, Option<String>)>,
}

impl Args {
    /// Splits `raw` into options and positionals. Options listed in
    /// `takes_value` consume the next argument as their value.
    pub fn parse(raw: &[String], takes_value: &[&str]) -> Result<Self, Failure> {
        let mut positional = Vec::new();
        let mut options = Vec::new();
        let mut i = 0;
        while i < raw.len() {
            let a = &raw[i];
            if let Some(body) = a.strip_prefix("--").or_else(|| {
                a.strip_prefix('-')
                    .filter(|b| !b.is_empty() && !b.starts_with(char::is_numeric))
            }) {
                if let Some((k, v)) = body.split_once('=') {
                    options.push((k.to_string(), Some(v.to_string())));
                } else if takes_value.contains(&body) {
                    let v = raw
                        .get(i + 1)
                        .ok_or_else(|| Failure::Usage(format!("option '{a}' needs a value")))?;
                    options.push((body.to_string(), Some(v.clone())));
                    i += 1;
                } else {
                    options.push((body.to_string(), None));
                }
            } else {
                positional.push(a.clone());
            }
            i += 1;
        }
        Ok(Self {
            positional,
            options,
        })
    }

    /// Positional arguments in order.
    pub fn positional(&self) -> &[String] {
        &self.positional
    }

    /// Whether `--name` was given (as a flag).
    pub fn flag(&self, name: &str) -> bool {
        self.options.iter().any(|(k, _)| k == name)
    }

    /// The value of the last `--name VALUE` given, if any (first of `names` that matches).
    pub fn value(&self, names: &[&str]) -> Option<&str> {
        self.options
            .iter()
            .rev()
            .find(|(k, _)| names.contains(&k.as_str()))
            .and_then(|(_, v)| v.as_deref())
    }

    /// Rejects options not in `known`, naming the first unknown one.
    pub fn only(&self, known: &[&str]) -> Result<(), Failure> {
        match self
            .options
            .iter()
            .find(|(k, _)| !known.contains(&k.as_str()))
        {
            Some((k, _)) => Err(Failure::Usage(format!(
                "unknown option '--{k}' (known: {})",
                known
                    .iter()
                    .map(|k| format!("--{k}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ))),
            None => Ok(()),
        }
    }
}
