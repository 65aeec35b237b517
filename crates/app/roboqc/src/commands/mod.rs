//! One module per subcommand.

pub mod check;
pub mod history;
pub mod info;
pub mod watch;
