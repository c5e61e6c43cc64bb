//! A small argument reader shared by the subcommands: `--flag`, `--key value`,
//! `--key=value`, `-o value` and positional arguments, with errors naming the
//! argument.

/// Parsed arguments of one subcommand.
pub struct Args {
    positional: Vec<String>,
    options: Vec<(String, Option<String>)>,
}

impl Args {
    /// Splits `raw` into options and positionals. Options listed in
    /// `takes_value` consume the next argument as their value.
    pub fn parse(raw: &[String], takes_value: &[&str]) -> Result<Self, String> {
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
                        .ok_or_else(|| format!("option '{a}' needs a value"))?;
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
    pub fn only(&self, known: &[&str]) -> Result<(), String> {
        match self
            .options
            .iter()
            .find(|(k, _)| !known.contains(&k.as_str()))
        {
            Some((k, _)) => Err(format!(
                "unknown option '--{k}' (known: {})",
                known
                    .iter()
                    .map(|k| format!("--{k}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )),
            None => Ok(()),
        }
    }
}
