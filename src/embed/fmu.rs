//! `flexdyn fmu`: a model file → an FMI 2.0 FMU (Model Exchange and Co-Simulation; a closed
//! chain, Co-Simulation only, its independent coordinates named by `--free`).
//!
//! The model is generated in-process; its tables (names, units, docs, bases) give the FMU's
//! variables through `flexdyn_fmi::Layout`, the same function the binary uses, so the value
//! references of the description and of the binary agree. The binary is a `cdylib` crate
//! (the generated module + `flexdyn_fmi::export_fmi2!`) built by [`super::cargo`]; it depends
//! only on the model and the drive, so every parameter set of one model reuses it: start
//! values travel in `resources/start_values.txt` and in the description.

use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::PathBuf;

use flexdyn_codegen::Derived;
use flexdyn_fmi::layout::Role;
use flexdyn_fmi::{DriveKind, Layout, ModelInfo, Named};
use flexdyn_runtime::SiUnit;

use super::cargo::{self, CrateSpec, Dep};
use crate::app::{Config, ModelKind};

/// Why an FMU could not be made.
#[derive(Debug, thiserror::Error, miette::Diagnostic)]
pub enum FmuError {
    /// The model file is bad: its diagnostics, rendered (`path:line:column`, caret, help).
    #[error("{}", .0.rendered.trim_end())]
    Diagnostics(#[from] flexdyn_codegen::Failure),
    /// The generator could not emit the model's Rust (an internal error).
    #[error(transparent)]
    Emit(#[from] flexdyn_codegen::EmitError),
    /// The model does not fit an FMU as asked (no recipe, a drive mismatch, a closed chain's
    /// independent coordinates missing or wrong), or values are missing or unknown, said in
    /// a sentence.
    #[error("{0}")]
    Model(String),
    /// The configuration was refused.
    #[error(transparent)]
    Config(#[from] crate::app::AppError),
    /// Building the binary failed.
    #[error(transparent)]
    Build(#[from] cargo::BuildError),
    /// Writing the FMU failed.
    #[error("cannot write {}: {cause}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        cause: String,
    },
}

fn named(item: &flexdyn_codegen::TableEntry) -> Named {
    let unit = item.unit.as_deref().unwrap_or("").trim().to_string();
    let [kg, m, s, rad] = flexdyn_codegen::si_exponents(&unit).unwrap_or([0; 4]);
    Named {
        name: item.name.clone(),
        unit,
        si: SiUnit::new(kg, m, s, rad),
        doc: item.doc.clone().unwrap_or_default(),
    }
}

/// The layout information of a derived model (what `ModelInfo::of` gives for the compiled
/// one: both read the same tables).
pub fn model_info(d: &Derived) -> ModelInfo {
    ModelInfo {
        name: d.name.clone(),
        description: d.description.clone().unwrap_or_default(),
        params: d.params.iter().map(named).collect(),
        coords: d.coords.iter().map(named).collect(),
        prescribed: d.prescribed.iter().map(named).collect(),
        families: d.bases.iter().map(|b| b.name.clone()).collect(),
        inputs: d.inputs.iter().map(named).collect(),
        constraints: d.constraints.iter().map(|c| c.entry.name.clone()).collect(),
    }
}

/// What `flexdyn fmu` was asked for.
#[derive(Clone, Debug, Default)]
pub struct FmuRequest {
    /// The model file.
    pub model: PathBuf,
    /// Where the FMU goes (default `<model name>.fmu` in the current folder).
    pub out: Option<PathBuf>,
    /// A configuration TOML (3-RPR keys) for the start values.
    pub config: Option<PathBuf>,
    /// `NAME=VALUE` overrides: an FMU parameter name, or a configuration key.
    pub set: Vec<(String, f64)>,
    /// The drive (default: the trajectory for 3-RPR models, inputs otherwise).
    pub drive: Option<DriveKind>,
    /// A closed chain's independent coordinates: their start values are kept when
    /// initialization ends, the others are solved for from the constraints.
    pub free: Vec<String>,
    /// The build directory (default [`cargo::default_build_dir`]).
    pub build_dir: Option<PathBuf>,
}

/// What was made.
#[derive(Clone, Debug)]
pub struct FmuReport {
    /// The FMU file.
    pub path: PathBuf,
    /// Its model identifier.
    pub model_identifier: String,
    /// Its GUID.
    pub guid: String,
    /// The drive built in.
    pub drive: Option<DriveKind>,
    /// Whether the FMU is Co-Simulation only (a closed chain).
    pub co_simulation_only: bool,
    /// Number of variables.
    pub variables: usize,
}

/// The 3-RPR configuration that supplies start values: `--config`, else a TOML beside the
/// model file with its stem, else the shipped defaults of a model of that name.
fn configuration(req: &FmuRequest, name: &str) -> Result<Option<Config>, FmuError> {
    let kind = ModelKind::parse(name).ok();
    if let Some(path) = &req.config {
        return Ok(Some(Config::from_file(path, kind)?));
    }
    let beside = req.model.with_extension("toml");
    if beside.is_file() {
        return Ok(Some(Config::from_file(&beside, kind)?));
    }
    Ok(match kind {
        Some(k) => Some(Config::defaults(k)?),
        None => None,
    })
}

/// The start values of parameters and settings, by FMU variable name.
fn start_values(
    layout: &Layout,
    mut cfg: Option<&mut Config>,
    set: &[(String, f64)],
) -> Result<(BTreeMap<String, f64>, Option<f64>), FmuError> {
    let is_var = |n: &str| layout.needs_start().any(|v| v.name == n);
    // Configuration keys first (they may change derived parameters: `--set G=…` → KAG).
    for (name, value) in set.iter().filter(|(n, _)| !is_var(n)) {
        match cfg.as_deref_mut() {
            Some(c) => c.set_value(name, *value)?,
            None => {
                let valid: Vec<&str> = layout.needs_start().map(|v| v.name.as_str()).collect();
                return Err(FmuError::Model(format!(
                    "`{name}` is not a parameter of model `{}`; its parameters are: {}",
                    layout.info.name,
                    valid.join(", ")
                )));
            }
        }
    }
    let mut starts = BTreeMap::new();
    let mut stop = None;
    if let Some(c) = cfg.as_deref() {
        let params = c.model_params()?;
        for v in layout.needs_start() {
            let value = match v.role {
                Role::Param(_) => params.get(v.name.as_str()).copied(),
                Role::Setting(s) => c.get_opt(s.name()),
                _ => None,
            };
            if let Some(x) = value {
                starts.insert(v.name.clone(), x);
            }
        }
        stop = Some(c.t_end());
    }
    for v in layout.needs_start() {
        if let Role::Setting(s) = v.role
            && let Some(x) = s.default_start()
        {
            starts.entry(v.name.clone()).or_insert(x);
        }
    }
    for (name, value) in set.iter().filter(|(n, _)| is_var(n)) {
        starts.insert(name.clone(), *value);
    }
    Ok((starts, stop))
}

/// The FMI platform folder and library extension of this machine.
fn platform() -> (&'static str, &'static str) {
    if cfg!(windows) {
        ("win64", "dll")
    } else if cfg!(target_os = "macos") {
        ("darwin64", "dylib")
    } else {
        ("linux64", "so")
    }
}

/// The FMU crate's `src/lib.rs`.
fn lib_rs(name: &str, guid: &str, drive: DriveKind, layout: &Layout) -> String {
    let drive = match drive {
        DriveKind::Trajectory => "Trajectory",
        DriveKind::Inputs => "Inputs",
    };
    let free: Vec<String> = if layout.closed() {
        layout
            .free_indices()
            .iter()
            .map(|&k| format!("{:?}", layout.info.coords[k].name))
            .collect()
    } else {
        Vec::new()
    };
    let free = free.join(", ");
    let chain = if layout.closed() {
        ", constraints = model::C"
    } else {
        ""
    };
    format!(
        "//! FMI 2.0 FMU of the model `{name}`, written by `flexdyn fmu` — do not edit.\n\
         //! `model.rs` is the generated module (`flexdyn emit`); `flexdyn_fmi::export_fmi2!`\n\
         //! defines the `fmi2*` functions over its `GeneratedModel` implementation.\n\n\
         #[allow(dead_code, clippy::all)]\n\
         mod model;\n\n\
         const SPEC: flexdyn_fmi::abi::Spec = flexdyn_fmi::abi::Spec {{\n    \
             guid: \"{guid}\",\n    \
             drive: flexdyn_fmi::DriveKind::{drive},\n    \
             free: &[{free}],\n\
         }};\n\n\
         flexdyn_fmi::export_fmi2!(model::Model, model::N, model::P, SPEC{chain});\n"
    )
}

/// Builds the FMU a request describes.
///
/// # Errors
/// A model error (rendered diagnostics in the message), missing values (all listed), a
/// drive or basis that does not fit, a build or write failure.
pub fn build_fmu(req: &FmuRequest) -> Result<FmuReport, FmuError> {
    let shown = req.model.display().to_string();
    let source = flexdyn_codegen::read_model(&req.model, &shown)?;
    let opts = flexdyn_codegen::GenerateOptions::default();
    let derived = flexdyn_codegen::derive(&shown, &source, &opts)?;
    let code = flexdyn_codegen::emit(&derived, &shown)?;
    let info = model_info(&derived);
    let drive = req
        .drive
        .unwrap_or_else(|| flexdyn_fmi::recipe::default_drive(&info));
    let layout = Layout::new(info, drive, &req.free).map_err(FmuError::Model)?;
    let name = layout.info.name.clone();

    let mut cfg = configuration(req, &name)?;
    let (starts, stop) = start_values(&layout, cfg.as_mut(), &req.set)?;

    // The GUID covers what fixes the interface: the model text, the drive, the independent
    // coordinates of a closed chain, this version.
    let mut id = source.clone().into_bytes();
    id.extend_from_slice(format!("\0{}\0{}", drive.name(), env!("CARGO_PKG_VERSION")).as_bytes());
    if layout.closed() {
        id.extend_from_slice(format!("\0{}", req.free.join(",")).as_bytes());
    }
    let guid = flexdyn_fmi::guid(&id);
    let tool = format!("flexdyn {}", env!("CARGO_PKG_VERSION"));
    let xml = flexdyn_fmi::model_description(
        &layout,
        &flexdyn_fmi::DescriptionOptions {
            guid: &guid,
            starts: &starts,
            tool: &tool,
            stop_time: stop,
        },
    )
    .map_err(|e| FmuError::Model(format!("model `{name}`: {e}")))?;
    let start_text = flexdyn_fmi::description::start_values_text(&layout, &starts);

    let lib = lib_rs(&name, &guid, drive, &layout);
    let spec = CrateSpec {
        package: format!("fmu-{}-{}", name.replace('_', "-"), drive.name()),
        lib_name: name.clone(),
        crate_types: vec!["cdylib"],
        deps: vec![Dep::Runtime, Dep::Fmi],
        files: vec![
            ("src/lib.rs".into(), lib.clone()),
            ("src/model.rs".into(), code.clone()),
        ],
    };
    let build_dir = req
        .build_dir
        .clone()
        .unwrap_or_else(cargo::default_build_dir);
    let built = cargo::build(&spec, &build_dir)?;
    let so = &built.artifacts[0];
    let binary = std::fs::read(so).map_err(|e| FmuError::Write {
        path: so.clone(),
        cause: e.to_string(),
    })?;

    let out = req
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("{name}.fmu")));
    let (plat, ext) = platform();
    let files: Vec<(String, &[u8])> = vec![
        ("modelDescription.xml".into(), xml.as_bytes()),
        (format!("binaries/{plat}/{name}.{ext}"), &binary),
        (
            format!("resources/{}", flexdyn_fmi::description::START_VALUES),
            start_text.as_bytes(),
        ),
        ("sources/lib.rs".into(), lib.as_bytes()),
        (format!("sources/{name}.rs"), code.as_bytes()),
    ];
    let zipped = zip_files(&files).map_err(|cause| FmuError::Write {
        path: out.clone(),
        cause,
    })?;
    crate::output::write_atomic(&out, &zipped).map_err(|e| FmuError::Write {
        path: out.clone(),
        cause: e.cause.to_string(),
    })?;
    Ok(FmuReport {
        path: out,
        model_identifier: name,
        guid,
        drive: layout.drive,
        co_simulation_only: layout.closed(),
        variables: layout.vars.len(),
    })
}

/// A zip archive of `files`, deflated, with fixed timestamps (the same inputs give the same
/// bytes).
fn zip_files(files: &[(String, &[u8])]) -> Result<Vec<u8>, String> {
    let mut buf = std::io::Cursor::new(Vec::new());
    {
        let mut z = zip::ZipWriter::new(&mut buf);
        let options = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .last_modified_time(zip::DateTime::default());
        for (name, bytes) in files {
            z.start_file(name.as_str(), options)
                .map_err(|e| e.to_string())?;
            z.write_all(bytes).map_err(|e| e.to_string())?;
        }
        z.finish().map_err(|e| e.to_string())?;
    }
    Ok(buf.into_inner())
}
