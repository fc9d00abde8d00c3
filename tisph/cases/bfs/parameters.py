"""The turbulent backward-facing step's parameters and metrics (``cases/bfs/scene.py``), the
tables its laminar and 3D variants extend."""

from tisph.base.params import Param

#: the step's own parameters (the engine's are added by the Scene base)
STEP_PARAMETERS = {
    "re": Param(132000.0, "Reynolds number U H2 / nu", min=0.0, min_exclusive=True),
    "expansion_ratio": Param(1.5, "H2/H1", min=1.0, min_exclusive=True, max=10.0),
    "resolution": Param(30, "particles across the downstream channel H2", "int", min=6,
                        max=3000),
    "inlet_length": Param(4.0, "inlet channel length upstream of the step, in h",
                          min=1.0),
    "outlet_length": Param(30.0, "channel length downstream of the step, in h", min=4.0),
    "inlet_profile": Param("power", "inlet velocity profile", "choice",
                           ("power", "parabolic", "uniform")),
    "power_law": Param(7.0, "exponent n of the u ~ y^(1/n) inlet profile", min=1.0),
    "inflow_turbulence": Param(0.05, "RMS intensity of synthetic inflow turbulence "
                               "(fraction of U; 0 = none)", min=0.0, max=0.5),
    "turbulence_length": Param(0.5, "largest wavelength of the inflow turbulence, in H1",
                               min=0.01, max=10.0),
    "turbulence_min_length": Param(0.2, "smallest wavelength of the inflow turbulence, "
                                   "in H1 (at least 4 dx; 0 = 4 dx)", min=0.0, max=10.0),
    "ramp_time": Param(0.0, "inlet velocity ramp-up time (0: start at full speed from "
                       "the mass-consistent initial field)", min=0.0),
    "filter_length": Param(0.0, "fixed filter width Delta in step heights, the same at "
                           "every resolution (explicit-filter LES; 0 = filter_width x "
                           "smoothing length)", min=0.0, max=1.0),
    "wall_function": Param(True, "log-law wall functions (eq. 8-9)", "onoff"),
    "wall_function_mode": Param("instantaneous", "tau_w from this step or the previous",
                                "choice", ("instantaneous", "previous")),
    "wall_function_iterations": Param(1, "Newton iterations on eq. 9 per step", "int",
                                      min=1, max=100),
    "min_outflow_speed": Param(0.2, "least streamwise speed in the outflow buffer (U)",
                               min=0.0, max=2.0),
    "outlet_density": Param("reference", "outflow-buffer density: rho0 (p = 0, a pressure "
                            "outlet) or extrapolated from the fluid", "choice",
                            ("reference", "extrapolate")),
    "inlet_density": Param("reference", "inflow-buffer density: rho0, or the mean of the "
                           "fluid next to the inlet, time-filtered (zero-gradient "
                           "pressure; a laminar channel's pressure drop needs it)",
                           "choice", ("reference", "fluid_mean")),
    "sponge_length": Param(3.0, "outlet sponge layer length, in h (0 = none)", min=0.0),
    "sponge_rate": Param(20.0, "outlet sponge relaxation rate at the outlet (1/time)",
                         min=0.0),
    "volume_relaxation": Param(1.0, "relax the fluid region's total particle volume to "
                               "its start value over this time (0 = off)", min=0.0),
    "spare_fraction": Param(0.1, "parked particles for recycling, fraction of fluid",
                            min=0.001, max=0.5),
    "averaging_start": Param(-1.0, "start of time averaging; -1 = automatic: the later of "
                             "the probes' steadiness check and transient_time, at most "
                             "3/4 of the run", min=-1.0),
    "initial_state": Param("auto", "start from the default step's developed state at "
                           "t = 200 shipped with tisph (developed), from the scene's own "
                           "initial state (rest), or from the first where the run's set-up "
                           "is the default one (auto; cases/bfs/developed.py)", "choice",
                           ("auto", "developed", "rest")),
    "relaxation_time": Param(5.0, "after a start from another state (initial_state or "
                             "--init-from), the averaging starts no earlier than this "
                             "long after it, while the rates and wall values it does not "
                             "carry settle", min=0.0),
    "transient_time": Param(100.0, "the automatic averaging start is no earlier than this: "
                            "the default run's measured transient (its reattachment's "
                            "batch means trend until t = 100, docs/results.md)", min=0.0),
    "sample_interval": Param(0.05, "sim time between samples of the mean field",
                             min=0.0, min_exclusive=True),
    "batch_span": Param(2.0, "sim time per averaging batch", min=0.0, min_exclusive=True),
    "grid_spacing": Param(1.0, "mean-field grid spacing in particle spacings", min=0.25,
                          max=10.0),
}

#: what each metric of the step's summary means
STEP_METRICS = {
    "reattachment_length": "mean reattachment length x_R/h (mean u = 0 on the lower wall)",
    "reattachment_interval": "95 % confidence half-width from the batch means, counted as "
                             "the independent batches their serial correlation leaves (x/h)",
    "instantaneous_reattachment": "min/mean/max of the instantaneous x_R/h",
    "separation_points": "separation/reattachment points per wall (x/h)",
    "density_variation": "max |rho/rho0 - 1| over the fluid (paper requires < 1 %)",
    "mass_flux_balance": "(mass in - mass out)/mass in over the averaging window",
    "density_variation_p99": "largest 99th percentile of |rho/rho0 - 1| over the fluid, "
                             "samples every 0.5 time units in the averaging window",
    "density_above_1pct": "mean fraction of the fluid with |rho/rho0 - 1| > 1 %",
    "density_variation_worst": "time, value and place (x/h, y/h) of the largest sample",
    "density_variation_p50": "largest median of |rho/rho0 - 1| over the same samples",
    "density_variation_reason": "why the three figures above are null",
    "averaging_start": "start of the averaging window (sim time)",
    "averaging_window": "[start, end] of the mean field's averaging (sim time)",
    "samples": "mean-field samples averaged",
    "reattachment_batches": "x_R/h of each batch mean (their interval above)",
    "reattachment_effective_batches": "the independent batches the batch means amount to, "
                                      "K (1 - phi)/(1 + phi) for lag-1 correlation phi",
    "reattachment_length_stationary": "whether the averaging window is stationary: its batch "
                               "means neither trend nor differ between halves (each at "
                               "2.5 %, with their serial correlation; null: fewer than 4 "
                               "batches); a mean that is not is no result yet",
    "reattachment_length_stationarity": "the two tests behind it: drift across the window, "
                                 "trend_p, halves_difference, halves_p, lag1, "
                                 "effective_batches",
    "mass_in": "particles (of one mass) that entered through the inflow over the run",
    "mass_out": "particles that left through the outflow over the run",
    "profile_stations": "x/h of the profiles in profiles.csv (with a run folder)",
    "length_unit": "the unit of the lengths above",
    "wall_y_plus_max": "largest wall y+ of the wall functions at t_end",
    "wall_shear_stress_max": "largest wall shear stress of the wall functions at t_end",
}
