//! One module per subcommand.

pub mod check;
pub mod history;
pub mod hub;
pub mod info;
pub mod watch;
