//! Flag names in messages. Library errors speak domain terms ("0 bounce samples", "an energy
//! fraction of 1.5") because a library has no flags; the binary knows which flag set the value
//! and puts it in front: `dtit-build: error: --keep-energy: energy fraction 1.5: must be in (0, 1]`.
//! The other direction too: a flag that a run does not read is an error, not silently ignored
//! (as Mitsuba 3 rejects unreferenced properties).

/// Adds the flag behind a library error to its message.
pub trait FlagContext<T, E> {
    /// `flag_of` names the flag that set the value the error is about, if one did.
    fn flagged(self, flag_of: impl FnOnce(&E) -> Option<&'static str>) -> anyhow::Result<T>;
}

impl<T, E> FlagContext<T, E> for Result<T, E>
where
    E: std::error::Error + Send + Sync + 'static,
{
    fn flagged(self, flag_of: impl FnOnce(&E) -> Option<&'static str>) -> anyhow::Result<T> {
        self.map_err(|e| match flag_of(&e) {
            Some(flag) => anyhow::Error::new(e).context(flag),
            None => anyhow::Error::new(e),
        })
    }
}

/// A flag given to a run that does not read it.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error("{flag} does not apply to a {what} ({why})")]
pub struct NotApplicable {
    /// The flag, e.g. `--terms`.
    pub flag: &'static str,
    /// What the run works on, e.g. `dtit model`.
    pub what: String,
    /// Why not, and what to do instead.
    pub why: &'static str,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    enum LibError {
        #[error("energy fraction {0}: must be in (0, 1]")]
        Energy(f64),
        #[error("the file is truncated")]
        Truncated,
    }

    fn flag_of(e: &LibError) -> Option<&'static str> {
        match e {
            LibError::Energy(_) => Some("--keep-energy"),
            LibError::Truncated => None,
        }
    }

    #[test]
    fn the_flag_goes_in_front_of_the_domain_message() {
        let e = Err::<(), _>(LibError::Energy(1.5)).flagged(flag_of).unwrap_err();
        assert_eq!(format!("{e:#}"), "--keep-energy: energy fraction 1.5: must be in (0, 1]");
        // The library error stays reachable for callers that match on it.
        assert!(matches!(e.downcast_ref::<LibError>(), Some(LibError::Energy(_))));
        let e = Err::<(), _>(LibError::Truncated).flagged(flag_of).unwrap_err();
        assert_eq!(format!("{e:#}"), "the file is truncated");
    }

    #[test]
    fn not_applicable_names_the_flag_and_the_alternative() {
        let e = NotApplicable { flag: "--rotate-y", what: "dtit model".into(), why: "move the lights instead" };
        assert_eq!(e.to_string(), "--rotate-y does not apply to a dtit model (move the lights instead)");
    }
}
