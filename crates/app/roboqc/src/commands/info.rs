//! The commands that describe roboqc itself: `checks`, `explain`, `spec init`, `config show`.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Result, bail};
use comfy_table::{ContentArrangement, Table, presets::UTF8_FULL_CONDENSED};
use roboqc_checks::table::entry;
use roboqc_checks::{all_checks, spec_template};
use roboqc_pipeline::load_settings;

use crate::cli::{ConfigFormat, ListFormat, SpecArgs};

/// `roboqc checks`.
pub fn checks(format: ListFormat, out: &mut impl Write) -> Result<()> {
    let infos = all_checks();
    match format {
        ListFormat::Json => {
            let list: Vec<_> = infos
                .iter()
                .map(|i| serde_json::json!({"code": i.code, "name": i.name, "category": i.category.as_str(), "summary": i.summary}))
                .collect();
            writeln!(out, "{}", serde_json::to_string_pretty(&list)?)?;
        }
        ListFormat::Table => {
            let mut table = Table::new();
            table
                .load_preset(UTF8_FULL_CONDENSED)
                .set_content_arrangement(ContentArrangement::Dynamic)
                .set_width(terminal_width())
                .set_header(vec!["code", "name", "category", "what it checks"]);
            for info in infos {
                table.add_row(vec![
                    info.code,
                    info.name,
                    info.category.as_str(),
                    info.summary,
                ]);
            }
            writeln!(
                out,
                "{table}\n\n`roboqc explain CODE` shows a check's full documentation."
            )?;
        }
    }
    Ok(())
}

/// `roboqc explain CODE`: the check's documentation, the column kinds it judges, and its
/// settings as the spec in force sets them (`--spec`, `$ROBOQC_SPEC`, `./roboqc.toml`, else the
/// defaults), each beside its default when they differ.
pub fn explain(key: &str, spec: &SpecArgs, out: &mut impl Write) -> Result<()> {
    let Some(entry) = entry(key) else {
        bail!("`{key}` is not a check\nhint: `roboqc checks` lists every code and name");
    };
    let info = entry.info;
    let doc: String = info
        .doc
        .lines()
        .map(str::trim_start)
        .collect::<Vec<_>>()
        .join("\n")
        .replace("**", "");
    writeln!(
        out,
        "{} {} ({})\n\n{}",
        info.code,
        info.name,
        info.category.as_str(),
        doc.trim()
    )?;
    if !info.judges.is_empty() {
        let kinds: Vec<&str> = info.judges.iter().map(|kind| kind.as_str()).collect();
        writeln!(
            out,
            "\nJudges columns of kind: {}\n(`[kinds]` in roboqc.toml corrects a column's kind)",
            kinds.join(", ")
        )?;
    }
    if !entry.fields.is_empty() {
        let settings = load_settings(&spec.choice(), None)?;
        let source = settings.source.as_ref().map_or_else(
            || "the built-in defaults".to_owned(),
            |path| path.display().to_string(),
        );
        let current = (entry.values)(&settings.spec.checks);
        let defaults = (entry.values)(&roboqc_checks::spec::ChecksSpec::default());
        writeln!(
            out,
            "\nSettings in force ([checks.{}], from {source}):",
            info.name
        )?;
        for ((key, value), (_, default)) in current.iter().zip(&defaults) {
            if value == default {
                writeln!(out, "  {key} = {value}")?;
            } else {
                writeln!(out, "  {key} = {value}   (default {default})")?;
            }
        }
    }
    Ok(())
}

/// `roboqc spec init`.
pub fn spec_init(out: &mut impl Write) -> Result<()> {
    write!(out, "{}", spec_template())?;
    Ok(())
}

/// `roboqc config show`.
pub fn config_show(
    args: &SpecArgs,
    dataset: Option<&PathBuf>,
    format: ConfigFormat,
    out: &mut impl Write,
) -> Result<()> {
    let settings = load_settings(&args.choice(), dataset.map(PathBuf::as_path))?;
    let source = settings.source.as_ref().map_or_else(
        || "built-in defaults (no roboqc.toml found)".to_owned(),
        |p| p.display().to_string(),
    );
    match format {
        ConfigFormat::Toml => {
            writeln!(out, "# spec: {source}\n# spec hash: {}", settings.hash)?;
            if !settings.limits.is_empty() || !settings.column_limits.is_empty() {
                writeln!(
                    out,
                    "# resolved limits (roboqc.toml [limits] over the URDF):"
                )?;
                for quantity in roboqc_model::Quantity::ALL {
                    for (name, (low, high)) in settings.limits.of(quantity) {
                        writeln!(out, "#   {} {name} = [{low}, {high}]", quantity.as_str())?;
                    }
                }
                for (column, (low, high)) in &settings.column_limits {
                    writeln!(out, "#   {column} = [{low}, {high}]")?;
                }
            }
            writeln!(out, "{}", toml::to_string_pretty(&settings.spec)?)?;
        }
        ConfigFormat::Json => {
            let value = serde_json::json!({
                "source": source,
                "spec_hash": settings.hash,
                "limits": settings.limits,
                "column_limits": settings.column_limits,
                "spec": settings.spec,
            });
            writeln!(out, "{}", serde_json::to_string_pretty(&value)?)?;
        }
    }
    Ok(())
}

/// The width to render for: the terminal stdout is, else `$COLUMNS`, else the terminal stderr
/// is (`roboqc check ds | less`), else 100 columns.
pub fn terminal_width() -> u16 {
    console::Term::stdout()
        .size_checked()
        .map(|(_, w)| w)
        .or_else(|| {
            std::env::var("COLUMNS")
                .ok()
                .and_then(|c| c.trim().parse::<u16>().ok())
        })
        .or_else(|| console::Term::stderr().size_checked().map(|(_, w)| w))
        .map_or(100, |w| w.max(40))
}
