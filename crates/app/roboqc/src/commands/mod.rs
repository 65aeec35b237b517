//! One module per subcommand.

pub mod check;
pub mod history;
pub mod info;
mod pixels;
pub mod watch;
