//! A tutorial, from a free energy to a run on the adaptive mesh, with and without
//! flow: write a model, read what the macro derived from it, evaluate its kernels
//! at a point, and run it. Every step is a doctest of this page that compiles and
//! runs (`cargo test -p onsager --doc tutorial`); the grids and end times are tiny
//! so that the runs take seconds.
//!
//! # 1. Write a model
//!
//! A drop of one fluid in another: a conserved volume fraction `c` with the
//! double-well free energy `f = (3σ/ℓ) c²(1 − c)² + 3σℓ |∇c|²` (the planar interface
//! has excess energy σ and length ℓ), Cahn–Hilliard dynamics `∂c/∂t = ∇·(M ∇μ)`, and
//! a density and viscosity for the flow coupling:
//!
//! ```
//! onsager::model! {
//!     /// A Cahn–Hilliard drop of surface tension sigma.
//!     pub struct Drop;
//!     /// Surface tension σ.
//!     param sigma = 1.0;
//!     /// Interface length ℓ.
//!     param ell = 0.08;
//!     /// Cahn–Hilliard mobility M.
//!     param M = 1e-3;
//!     /// Volume fraction of the drop.
//!     species c;
//!     energy bulk = 3 * sigma / ell * c.powi(2) * (1 - c).powi(2);
//!     energy gradient = 3 * sigma * ell * norm_sq(grad(c));
//!     evolve c = cahn_hilliard(M);
//!     density = 1 + c.max(0).min(1);
//!     viscosity = 0.1 + 0.1 * c.max(0).min(1);
//! }
//!
//! // The model as written is kept beside the generated type.
//! assert!(Drop::SOURCE.starts_with("/// A Cahn–Hilliard drop of surface tension sigma."));
//! assert_eq!(Drop::default().params.ell, 0.08);
//! ```
//!
//! # 2. Look at what the macro derived
//!
//! The macro derived `μ = δF/δc = ∂f/∂c − ∇·(∂f/∂∇c)`, the Cahn–Hilliard flux and
//! the capillary forcing, simplified them and emitted the kernels of `Model<D>`. The
//! derived equations, in plain text and LaTeX, are in the model's `info()` (from
//! [`ModelDescription`](crate::runtime::ModelDescription), which needs no
//! dimension; `onsager derive` prints them for the built-in models):
//!
//! ```
//! # onsager::model! {
//! #     /// A Cahn–Hilliard drop of surface tension sigma.
//! #     pub struct Drop;
//! #     /// Surface tension σ.
//! #     param sigma = 1.0;
//! #     /// Interface length ℓ.
//! #     param ell = 0.08;
//! #     /// Cahn–Hilliard mobility M.
//! #     param M = 1e-3;
//! #     /// Volume fraction of the drop.
//! #     species c;
//! #     energy bulk = 3 * sigma / ell * c.powi(2) * (1 - c).powi(2);
//! #     energy gradient = 3 * sigma * ell * norm_sq(grad(c));
//! #     evolve c = cahn_hilliard(M);
//! #     density = 1 + c.max(0).min(1);
//! #     viscosity = 0.1 + 0.1 * c.max(0).min(1);
//! # }
//! use onsager::runtime::ModelDescription;
//!
//! let info = Drop::default().info();
//! for eq in info.equations {
//!     println!("{}", eq.text);
//! }
//! let mu = info.equations.iter().find(|e| e.name == "δF/δc").expect("μ derived");
//! assert!(mu.text.starts_with("δF/δc = "));
//! assert!(info.has_flow, "density and viscosity declared");
//! assert_eq!(info.fields.len(), 1);
//! // The parameters by name, with their declared defaults.
//! let mut drop = Drop::default();
//! assert_eq!(drop.param("sigma"), Some(1.0));
//! drop.set_param("sigma", 0.5).unwrap();
//! assert_eq!(drop.params.sigma, 0.5);
//! ```
//!
//! # 3. Evaluate it
//!
//! The kernels take a [`Point`](crate::runtime::Point): the field values and
//! gradients there, and the potentials and their gradients where the caller has
//! them. At `c = 1/4` with `∇c = (2, 0)`:
//!
//! ```
//! # onsager::model! {
//! #     /// A Cahn–Hilliard drop of surface tension sigma.
//! #     pub struct Drop;
//! #     /// Surface tension σ.
//! #     param sigma = 1.0;
//! #     /// Interface length ℓ.
//! #     param ell = 0.08;
//! #     /// Cahn–Hilliard mobility M.
//! #     param M = 1e-3;
//! #     /// Volume fraction of the drop.
//! #     species c;
//! #     energy bulk = 3 * sigma / ell * c.powi(2) * (1 - c).powi(2);
//! #     energy gradient = 3 * sigma * ell * norm_sq(grad(c));
//! #     evolve c = cahn_hilliard(M);
//! #     density = 1 + c.max(0).min(1);
//! #     viscosity = 0.1 + 0.1 * c.max(0).min(1);
//! # }
//! use onsager::runtime::{Model, Point};
//!
//! let drop = Drop::default();
//! let (sigma, ell) = (1.0, 0.08);
//! let (value, grad) = ([0.25], [[2.0, 0.0]]);
//! let p = Point::new(&value, &grad, &[0.0], &[[0.0; 2]]).at([0.5, 0.5]);
//! // ∂f/∂c = (3σ/ℓ) · 2c(1 − c)(1 − 2c)
//! let mut dfdc = [0.0];
//! drop.local_potential(&p, &mut dfdc);
//! let want = 3.0 * sigma / ell * 2.0 * 0.25 * 0.75 * 0.5;
//! assert!((dfdc[0] - want).abs() <= 1e-12 * want);
//! // ∂f/∂∇c = 6σℓ ∇c
//! let mut flux = [[0.0; 2]];
//! drop.gradient_flux(&p, &mut flux);
//! assert!((flux[0][0] - 6.0 * sigma * ell * 2.0).abs() <= 1e-12);
//! assert_eq!(flux[0][1], 0.0);
//! // f = (3σ/ℓ) c²(1 − c)² + 3σℓ |∇c|²
//! let f = 3.0 * sigma / ell * 0.0625 * 0.5625 + 3.0 * sigma * ell * 4.0;
//! assert!((drop.energy_density(&p) - f).abs() <= 1e-12 * f);
//! ```
//!
//! # 4. Run it, alone and coupled to flow
//!
//! A run is a [`RunConfig`](crate::runtime::driver::RunConfig) (the TOML of `onsager
//! run --config`) given to [`driver::run`](crate::runtime::driver::run). Without a
//! `[flow]` section the model evolves alone; with one (2D) it is carried by the
//! incompressible flow that its capillary forcing drives, and the outputs gain the
//! velocity and the pressure. The same loop writes the frames, the CSV series and the
//! checkpoint of both.
//!
//! ```
//! # onsager::model! {
//! #     /// A Cahn–Hilliard drop of surface tension sigma.
//! #     pub struct Drop;
//! #     /// Surface tension σ.
//! #     param sigma = 1.0;
//! #     /// Interface length ℓ.
//! #     param ell = 0.08;
//! #     /// Cahn–Hilliard mobility M.
//! #     param M = 1e-3;
//! #     /// Volume fraction of the drop.
//! #     species c;
//! #     energy bulk = 3 * sigma / ell * c.powi(2) * (1 - c).powi(2);
//! #     energy gradient = 3 * sigma * ell * norm_sq(grad(c));
//! #     evolve c = cahn_hilliard(M);
//! #     density = 1 + c.max(0).min(1);
//! #     viscosity = 0.1 + 0.1 * c.max(0).min(1);
//! # }
//! use onsager::runtime::driver::{run, RunConfig};
//!
//! let alone = r#"
//! [domain]
//! hi = [1.0, 1.0]
//! base_cells = [16, 16]
//!
//! [time]
//! t_end = 1.0
//! max_steps = 3
//!
//! [output]
//! vtk_frames = 1
//! csv_every = 1
//!
//! [initial]
//! width = 0.16
//! [[initial.shapes]]
//! kind = "background"
//! values = { c = 0.0 }
//! [[initial.shapes]]
//! kind = "sphere"
//! centre = [0.5, 0.5]
//! radius = 0.25
//! values = { c = 1.0 }
//! "#;
//! // Walls all round, so no-slip for the flow; σ for the capillary Δt limit.
//! let coupled = format!("{alone}\n[flow]\nsurface_tension = 1.0\n");
//! let dir = std::env::temp_dir().join(format!("onsager-tutorial-{}", std::process::id()));
//! for (name, text) in [("alone", alone.to_string()), ("coupled", coupled)] {
//!     let config = RunConfig::from_toml_str(&text).unwrap();
//!     let out = dir.join(name);
//!     let summary = run::<2, _>(Drop::default(), &config, &out, None, |_| {}).unwrap();
//!     assert_eq!(summary.steps, 3);
//!     let csv = std::fs::read_to_string(&summary.csv).unwrap();
//!     let header = csv.lines().next().unwrap();
//!     assert!(header.starts_with("time,step,dt,free_energy,total_c,cells_level_0"));
//!     // The initial row and one per step.
//!     assert_eq!(csv.lines().count(), 1 + 4);
//!     let frame = std::fs::read_to_string(out.join("fields_00000.vtu")).unwrap();
//!     let flow = name == "coupled";
//!     assert_eq!(header.contains("kinetic_energy"), flow);
//!     assert_eq!(frame.contains("Name=\"u\""), flow);
//!     assert!(summary.checkpoint.is_file());
//!     let column = |k: usize| -> Vec<f64> {
//!         let cell = |l: &str| l.split(',').nth(k).unwrap().parse::<f64>().unwrap();
//!         csv.lines().skip(1).map(cell).collect()
//!     };
//!     // Walls all round: the amount of drop Σ c ΔV is conserved, to rounding.
//!     let total = column(4);
//!     assert!(total.iter().all(|t| (t - total[0]).abs() <= 1e-12 * total[0]), "{total:?}");
//!     // Alone, Cahn–Hilliard only lowers the free energy.
//!     if !flow {
//!         let energy = column(3);
//!         assert!(energy.windows(2).all(|w| w[1] <= w[0]), "{energy:?}");
//!     }
//! }
//! std::fs::remove_dir_all(&dir).unwrap();
//! ```
