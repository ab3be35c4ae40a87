//! The platform's file dialogs, and the report's tables written as files (CSV, Markdown, LaTeX)
//! where the user chooses (a download in the browser).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use driftlab_engine::files::write_atomic;
use driftlab_engine::report::Table;

/// A text format of the report's tables.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TableFormat {
    /// Comma-separated values, full precision.
    Csv,
    /// GitHub-flavoured Markdown.
    Markdown,
    /// LaTeX with booktabs.
    Latex,
}

impl TableFormat {
    /// All three.
    pub const ALL: [TableFormat; 3] = [TableFormat::Csv, TableFormat::Markdown, TableFormat::Latex];
    /// Button text.
    pub fn name(self) -> &'static str {
        match self {
            TableFormat::Csv => "CSV",
            TableFormat::Markdown => "Markdown",
            TableFormat::Latex => "LaTeX",
        }
    }
    /// File extension.
    pub fn extension(self) -> &'static str {
        match self {
            TableFormat::Csv => "csv",
            TableFormat::Markdown => "md",
            TableFormat::Latex => "tex",
        }
    }
    /// `table` in this format (the engine's renderers).
    pub fn render(self, table: &Table) -> String {
        match self {
            TableFormat::Csv => table.to_csv(),
            TableFormat::Markdown => table.to_markdown(),
            TableFormat::Latex => table.to_latex(),
        }
    }
}

/// Creates the folder `path` goes in, if it has one.
pub fn create_parent(path: &Path) -> Result<()> {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display())),
        _ => Ok(()),
    }
}

/// Writes each table as `<dir>/<name>.<ext>`; returns the files written.
pub fn write_tables(tables: &[Table], format: TableFormat, dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut written = Vec::new();
    for t in tables {
        let path = dir.join(format!("{}.{}", t.name, format.extension()));
        write_atomic(&path, format.render(t).as_bytes()).with_context(|| format!("writing {}", path.display()))?;
        written.push(path);
    }
    Ok(written)
}

/// Asks for a folder and writes the tables there (in the browser: downloads them); returns what
/// to tell the user.
pub fn save_tables_dialog(tables: &[Table], format: TableFormat) -> String {
    #[cfg(target_arch = "wasm32")]
    {
        // The browser downloads one file: the table, or all of them one after the other.
        let name = match tables {
            [one] => format!("{}.{}", one.name, format.extension()),
            _ => format!("driftlab_tables.{}", format.extension()),
        };
        let text: Vec<String> = tables.iter().map(|t| format.render(t)).collect();
        match crate::platform::download::download(&name, text.join("\n").as_bytes()) {
            Ok(()) => format!("downloaded {name}"),
            Err(e) => format!("download failed: {e}"),
        }
    }
    #[cfg(not(target_arch = "wasm32"))]
    {
        let Some(dir) = pick_folder("Folder for the tables") else { return "export cancelled".into() };
        match write_tables(tables, format, &dir) {
            Ok(files) => format!("wrote {} {} file(s) to {}", files.len(), format.name(), dir.display()),
            Err(e) => format!("export failed: {e:#}"),
        }
    }
}

/// A folder chosen in the native dialog (`None`: cancelled, or no dialog on this platform).
pub fn pick_folder(title: &str) -> Option<PathBuf> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        rfd::FileDialog::new().set_title(title).pick_folder()
    }
    #[cfg(target_arch = "wasm32")]
    {
        let _ = title;
        None
    }
}

/// A file chosen in the native dialog, filtered to `extensions`.
pub fn pick_file(title: &str, extensions: &[&str]) -> Option<PathBuf> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        rfd::FileDialog::new().set_title(title).add_filter(title, extensions).pick_file()
    }
    #[cfg(target_arch = "wasm32")]
    {
        let _ = (title, extensions);
        None
    }
}

/// Several sequence folders chosen in the native dialog.
pub fn pick_folders(title: &str) -> Vec<PathBuf> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        rfd::FileDialog::new().set_title(title).pick_folders().unwrap_or_default()
    }
    #[cfg(target_arch = "wasm32")]
    {
        let _ = title;
        Vec::new()
    }
}

/// Several EuRoC zips chosen in the native dialog.
pub fn pick_zips() -> Vec<PathBuf> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        rfd::FileDialog::new()
            .set_title("EuRoC .zip, ROS .bag or .mcap files")
            .add_filter("EuRoC zip, ROS bag, MCAP", &["zip", "bag", "mcap"])
            .pick_files()
            .unwrap_or_default()
    }
    #[cfg(target_arch = "wasm32")]
    {
        Vec::new()
    }
}

/// A file to save, suggested as `name`.
pub fn save_file(title: &str, name: &str, extension: &str) -> Option<PathBuf> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        rfd::FileDialog::new().set_title(title).set_file_name(name).add_filter(extension, &[extension]).save_file()
    }
    #[cfg(target_arch = "wasm32")]
    {
        let _ = (title, name, extension);
        None
    }
}
