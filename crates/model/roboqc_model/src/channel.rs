//! References to columns of a numeric stream, as users write them in `roboqc.toml`.
//!
//! `observation.state` is the whole stream, `observation.state[6]` one column,
//! `observation.state[0:3]` a half-open range and `observation.state[6,13]` a list.

use std::fmt;

/// A stream name plus an optional selection of its columns.
#[derive(
    Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub struct ChannelRef {
    /// The stream's name, e.g. `observation.state`.
    pub stream: String,
    /// Selected columns; `None` means all of them.
    pub dims: Option<Vec<usize>>,
}

/// A channel reference that does not parse.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error(
    "`{text}` is not a channel reference: {reason} (write `stream`, `stream[6]`, `stream[0:3]` or `stream[6,13]`)"
)]
pub struct ChannelRefError {
    /// What the user wrote.
    pub text: String,
    /// What is wrong with it.
    pub reason: &'static str,
}

impl ChannelRef {
    /// The whole stream.
    pub fn whole(stream: impl Into<String>) -> Self {
        Self {
            stream: stream.into(),
            dims: None,
        }
    }

    /// Some columns of a stream.
    pub fn columns(stream: impl Into<String>, dims: Vec<usize>) -> Self {
        Self {
            stream: stream.into(),
            dims: Some(dims),
        }
    }

    /// Parses `stream`, `stream[i]`, `stream[a:b]` or `stream[i,j,…]`.
    pub fn parse(text: &str) -> Result<Self, ChannelRefError> {
        let error = |reason| ChannelRefError {
            text: text.to_owned(),
            reason,
        };
        let text = text.trim();
        let Some(open) = text.find('[') else {
            if text.is_empty() {
                return Err(error("the stream name is empty"));
            }
            return Ok(Self::whole(text));
        };
        let stream = &text[..open];
        let Some(inner) = text[open + 1..].strip_suffix(']') else {
            return Err(error("the `[` is not closed by a final `]`"));
        };
        if stream.is_empty() {
            return Err(error("the stream name is empty"));
        }
        let number = |part: &str| {
            part.trim()
                .parse::<usize>()
                .map_err(|_| error("a column index is not a whole number"))
        };
        let dims = if let Some((start, end)) = inner.split_once(':') {
            let (start, end) = (number(start)?, number(end)?);
            if end <= start {
                return Err(error("the range is empty"));
            }
            (start..end).collect()
        } else {
            inner
                .split(',')
                .map(number)
                .collect::<Result<Vec<_>, _>>()?
        };
        Ok(Self::columns(stream, dims))
    }
}

impl fmt::Display for ChannelRef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.dims {
            None => write!(f, "{}", self.stream),
            Some(dims) => {
                let list: Vec<String> = dims.iter().map(ToString::to_string).collect();
                write!(f, "{}[{}]", self.stream, list.join(","))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_every_form() {
        assert_eq!(
            ChannelRef::parse("action").unwrap(),
            ChannelRef::whole("action")
        );
        assert_eq!(
            ChannelRef::parse("observation.state[6]").unwrap(),
            ChannelRef::columns("observation.state", vec![6])
        );
        assert_eq!(
            ChannelRef::parse("observation.state[0:3]").unwrap(),
            ChannelRef::columns("observation.state", vec![0, 1, 2])
        );
        assert_eq!(
            ChannelRef::parse("qpos[6, 13]").unwrap(),
            ChannelRef::columns("qpos", vec![6, 13])
        );
        assert_eq!(
            ChannelRef::parse("qpos[6,13]").unwrap().to_string(),
            "qpos[6,13]"
        );
    }

    #[test]
    fn rejects_malformed() {
        assert!(ChannelRef::parse("").is_err());
        assert!(ChannelRef::parse("[3]").is_err());
        assert!(ChannelRef::parse("a[3").is_err());
        assert!(ChannelRef::parse("a[x]").is_err());
        assert!(ChannelRef::parse("a[3:3]").is_err());
    }
}
