# The `dyncal identify` verb: fit (or score) a black-box dynamic model on any CSV of inputs and output.
"""``dyncal identify``: black-box dynamic models from recorded data.

Examples::

    dyncal identify --data train.csv --validate val.csv --inputs m_inj,soi,egr_pos,vgt_pos,n_eng \\
        --output tq_brk --model narx --input-delays 5 --output-delays 1 --hidden 10 -o tq.json --json
    dyncal identify --data log.csv --split 0.7 --inputs a,b --output y --model auto --plot fit.png
    dyncal identify --evaluate tq.json --data other.csv --json

Scores are always the free-run simulation on the validation data. With
``--search N`` the structure options are the upper ends of the random ranges.
"""

from __future__ import annotations

import time

from ..errors import UserInputError
from ..identify import base, data as iddata, registry, search as idsearch
from ..identify.plots import plot_measured_vs_simulated
from ..identify.threads import limit_threads

# CLI option -> setting name per model kind (None: the option does not apply).
OPTION_SETTINGS = {
    "input_delays": {"polynomial": "input_delays", "narx": "input_delays"},
    "output_delays": {"polynomial": "output_delays", "narx": "output_delays"},
    "input_delay_start": {"polynomial": "input_delay_start", "narx": "input_delay_start"},
    "degree": {"polynomial": "degree"},
    "regressors": {"polynomial": "regressors"},
    "terms": {"polynomial": "max_terms"},
    "hidden": {"narx": "hidden"},
    "states": {"ssnn": "n_states"},
    "activations": {"ssnn": "activations"},
    "direct": {"ssnn": "direct"},
    "epochs": {"narx": "epochs", "ssnn": "epochs", "hw": "epochs"},
    "optimizer": {"narx": "optimizer", "ssnn": "optimizer"},
    "units": {"hw": "units"},
    "zeros": {"hw": "zeros"},
    "poles": {"hw": "poles"},
    "delay": {"hw": "delay"},
    "breakpoints": {"hw": "breakpoints"},
    "flat_ends": {"hw": "flat_ends"},
    "regularisation": {"narx": "regularisation", "ssnn": "regularisation", "hw": "regularisation"},
    "normalisation": {"polynomial": "normalisation", "narx": "normalisation", "ssnn": "normalisation",
                      "hw": "normalisation"},
}
VOLTERRA_FIXED = ("input_delays", "output_delays", "input_delay_start", "degree", "regressors", "terms")
"""Options the eq. 3.14 set fixes (lag 1, degree 2, its own terms, no selection)."""
AUTO_ORDER = ("volterra", "polynomial", "narx", "ssnn", "hw")


def _int_list(text: str) -> tuple:
    try:
        return tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise UserInputError(f"'{text}' is not a comma-separated list of integers", field="--hidden") from None


def register(subparsers) -> None:
    p = subparsers.add_parser("identify", help="black-box dynamic models (NARX, Volterra, SSNN, HW) from any CSV")
    p.add_argument("--data", action="append", metavar="CSV", required=True,
                   help="training record (repeat for several experiments); with --evaluate the data to score")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--validate", action="append", metavar="CSV", help="validation record(s)")
    g.add_argument("--split", type=float, help="train on this leading fraction of each record (default 0.7)")
    p.add_argument("--inputs", help="input column names, comma-separated, in model order")
    p.add_argument("--output", help="output column name")
    p.add_argument("--model", default="auto", choices=registry.MODEL_CHOICES + ("auto",),
                   help="structure; auto fits every structure and keeps the best on validation")
    p.add_argument("--evaluate", metavar="MODEL_JSON", help="score a saved model on --data instead of fitting")
    p.add_argument("--input-delays", type=int, help="lags per input (polynomial, narx)")
    p.add_argument("--output-delays", type=int, help="output lags (polynomial, narx)")
    p.add_argument("--input-delay-start", type=int,
                   help="smallest input lag: 1 (default) = u(t-1) first, 0 = the output may react in the "
                        "same sample (polynomial, narx)")
    p.add_argument("--degree", type=int, help="polynomial degree")
    p.add_argument("--regressors", choices=("full", "volterra2", "eq4.15", "eq5.1"), help="polynomial term set")
    p.add_argument("--terms", type=int, help="most terms FROLS may select (polynomial)")
    p.add_argument("--hidden", type=_int_list, help="neurons per hidden layer, e.g. 10 or 11,4 (narx)")
    p.add_argument("--states", type=int, help="states of the SSNN (2-5)")
    p.add_argument("--activations", type=lambda s: tuple(a.strip() for a in s.split(",")),
                   help="SSNN units, e.g. tansig,purelin,logsig")
    p.add_argument("--direct", action="store_const", const=True,
                   help="SSNN with feed-through: x(t+1) = f(x(t), u(t+1))")
    p.add_argument("--epochs", type=int, help="training iterations (narx, ssnn, hw)")
    p.add_argument("--optimizer", choices=("auto", "lm", "lbfgs"), help="narx/ssnn optimiser")
    p.add_argument("--units", type=int, help="sigmoid units per input nonlinearity (hw)")
    p.add_argument("--zeros", type=int, help="zeros of each linear block (hw)")
    p.add_argument("--poles", type=int, help="poles of each linear block (hw)")
    p.add_argument("--delay", type=int, help="input delay of each linear block in samples (hw)")
    p.add_argument("--breakpoints", type=int, help="breakpoints of the output nonlinearity (hw)")
    p.add_argument("--flat-ends", action="store_const", const=True,
                   help="hold the HW output map beyond its breakpoints (as the ECU look-up does)")
    p.add_argument("--regularisation", type=float, help="L2 weight penalty (narx, ssnn, hw; default 1e-6)")
    p.add_argument("--normalisation", choices=iddata.NORMALISATIONS, help="signal normalisation kept in the model")
    p.add_argument("--search", type=int, default=0, metavar="N", help="random structure search with N trials")
    p.add_argument("--seed", type=int, default=0, help="seed of initial weights and of the search")
    p.add_argument("-o", "--model-file", metavar="JSON", help="write the model here")
    p.add_argument("--plot", metavar="PNG", help="measured vs simulated plot on the validation data")
    p.add_argument("--sample-time", type=float, default=0.1, help="seconds per sample for plots (default 0.1)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=run)


def _options_for(kind: str, args, explicit: bool) -> dict:
    """Settings of ``kind`` from the CLI options; an option that does not apply is refused if explicit."""
    opts = {}
    for opt, table in OPTION_SETTINGS.items():
        value = getattr(args, opt)
        if value is None:
            continue
        if kind == "volterra":
            key = None if opt in VOLTERRA_FIXED else table.get("polynomial")
        else:
            key = table.get(kind)
        if key is None:
            if explicit:
                raise UserInputError(f"--{opt.replace('_', '-')} does not apply to --model {kind}", field=opt)
            continue
        opts[key] = value
    if kind in ("narx", "ssnn", "hw"):
        opts["seed"] = args.seed
    return opts


def _load(args, inputs, output):
    train = [iddata.load_csv(p, inputs, output) for p in args.data]
    if args.validate:
        val = [iddata.load_csv(p, inputs, output) for p in args.validate]
    else:
        frac = 0.7 if args.split is None else args.split
        parts = [iddata.split_experiment(e, frac) for e in train]
        train, val = [a for a, _ in parts], [b for _, b in parts]
    return train, val


def _search_spec(kind: str, opts: dict) -> idsearch.SearchSpec:
    kw = {"structure": kind}
    if kind == "narx":
        for opt in ("input_delays", "output_delays", "epochs"):
            if opts.get(opt):
                kw[opt] = (1, int(opts.pop(opt)))
        hidden = opts.pop("hidden", None)
        if hidden:
            if len(hidden) == 1:
                kw.update(layers=(1, 1), neurons_single=(1, hidden[0]))
            else:
                kw.update(layers=(2, 2), neurons_first=(1, hidden[0]), neurons_second=(1, hidden[1]))
    else:
        if opts.get("n_states"):
            n = int(opts.pop("n_states"))
            kw["states"] = (min(2, n), n)
        if opts.get("epochs"):
            e = int(opts.pop("epochs"))
            kw["ssnn_epochs"] = (min(20, e), e)
    opts.pop("seed", None)
    kw["fixed"] = opts
    return idsearch.SearchSpec(**kw)


def _fit_one(kind: str, args, train, val) -> dict:
    """Fit one structure (or search it); returns model, timing and search info."""
    opts = _options_for(kind, args, explicit=args.model != "auto")
    t0 = time.perf_counter()
    if args.search and kind in idsearch.SEARCHABLE:
        spec = _search_spec(kind, opts)
        res = idsearch.random_search(spec, train, val, args.search, seed=args.seed)
        model = registry.model_from_dict(res["best"]["model"])
        info = {"trials": len(res["trials"]), "best_trial_seed": res["best"]["trial_seed"],
                "fits": [t["validation"]["fit_percent"] for t in res["trials"]],
                "failed": sum(1 for t in res["trials"] if t["error"])}
        return {"kind": kind, "model": model, "seconds": time.perf_counter() - t0, "search": info}
    model = registry.make_model(kind, opts).fit(train, val)
    return {"kind": kind, "model": model, "seconds": time.perf_counter() - t0, "search": None}


def _check_validation(val, max_lag: int):
    iddata.check_long_enough(val, max_lag, 0, what="validation with these delays")


def run(args) -> int:
    if args.model in ("narx", "ssnn", "auto") and not args.evaluate:
        import torch  # noqa: F401  (loaded now so that its thread count is limited too)
    limit_threads(1)  # small matrices on shared cores: extra threads only cost, and results stay reproducible
    if args.evaluate:
        return _evaluate(args)
    if not args.inputs or not args.output:
        raise UserInputError("--inputs and --output are required to fit a model", field="--inputs")
    inputs = [s.strip() for s in args.inputs.split(",") if s.strip()]
    train, val = _load(args, inputs, args.output)
    kinds = AUTO_ORDER if args.model == "auto" else (args.model,)
    t_all = time.perf_counter()
    fitted, failures = [], {}
    for kind in kinds:
        try:
            fitted.append(_fit_one(kind, args, train, val))
        except UserInputError as exc:
            if args.model != "auto" or "diverged" not in str(exc):
                raise
            failures[kind] = str(exc)
    if not fitted:
        raise UserInputError(f"every structure failed: {failures}")
    skip = max(f["model"].max_lag for f in fitted)
    _check_validation(val, skip)
    for f in fitted:
        f["validation"] = base.evaluate(f["model"], val, skip=skip)
    best = max(fitted, key=lambda f: (f["validation"]["fit_percent"], -f["model"].n_params))
    model, scores = best["model"], best["validation"]
    model.fit_info = dict(model.fit_info, validation=scores)
    if args.model_file:
        registry.save_model(model, args.model_file)
    if args.plot:
        e = val[0]
        plot_measured_vs_simulated(args.plot, e.y[skip:], model.simulate(e.u, e.y)[skip:],
                                   title=f"{best['kind']} ({model.n_params} parameters): fit "
                                         f"{scores['fit_percent']:.2f} %, R^2 {100 * scores['r2']:.2f} %",
                                   ylabel=model.output_name, sample_time=args.sample_time)
    out = {"model": best["kind"], "structure": model.structure, "n_params": model.n_params,
           "r2": scores["r2"], "r2_percent": 100.0 * scores["r2"], "fit_percent": scores["fit_percent"],
           "rmse": scores["rmse"], "n_validation_samples": scores["n_samples"],
           "train_seconds": best["seconds"], "total_seconds": time.perf_counter() - t_all,
           "train": model.fit_info.get("train"), "inputs": list(model.input_names), "output": model.output_name,
           "n_train_samples": sum(e.n_samples for e in train), "settings": base.settings_to_dict(model.settings),
           "model_file": args.model_file, "plot": args.plot, "search": best["search"]}
    if args.model == "auto":
        out["candidates"] = [{"model": f["kind"], "n_params": f["model"].n_params,
                              "fit_percent": f["validation"]["fit_percent"], "r2": f["validation"]["r2"],
                              "train_seconds": f["seconds"]} for f in fitted]
        out["failed"] = failures
    _report(args, out)
    return 0


def _evaluate(args) -> int:
    model = registry.load_model(args.evaluate)
    if isinstance(model, base.MimoModel):
        raise UserInputError("--evaluate scores single-output models; this file holds a MIMO model",
                             source=args.evaluate)
    inputs = [s.strip() for s in args.inputs.split(",")] if args.inputs else list(model.input_names)
    output = args.output or model.output_name
    if len(inputs) != len(model.input_names):
        raise UserInputError(f"{len(inputs)} inputs given; the model takes {len(model.input_names)} "
                             f"({', '.join(model.input_names)})", field="--inputs")
    exps = [iddata.load_csv(p, inputs, output) for p in args.data]
    _check_validation(exps, model.max_lag)
    scores = base.evaluate(model, exps)
    inside = True
    for e in exps:
        try:
            model.check_within_training_range(e.u, source=e.source)
        except UserInputError:
            inside = False
    if args.plot:
        e = exps[0]
        plot_measured_vs_simulated(args.plot, e.y, model.simulate(e.u, e.y), ylabel=model.output_name,
                                   title=f"{model.structure}: fit {scores['fit_percent']:.2f} %",
                                   sample_time=args.sample_time)
    out = {"model": model.structure, "structure": model.structure, "n_params": model.n_params,
           "r2": scores["r2"], "r2_percent": 100.0 * scores["r2"], "fit_percent": scores["fit_percent"],
           "rmse": scores["rmse"], "n_validation_samples": scores["n_samples"], "train_seconds": 0.0,
           "within_training_range": inside, "inputs": list(model.input_names), "output": model.output_name}
    _report(args, out)
    return 0


def _report(args, out: dict) -> None:
    if args.json:
        from . import emit_json

        emit_json(out)
        return
    print(f"{out['model']}: {out['n_params']} parameters, validation (free run) R^2 {out['r2_percent']:.2f} %, "
          f"fit {out['fit_percent']:.2f} %, RMSE {out['rmse']:.4g}, trained in {out['train_seconds']:.1f} s")
    for c in out.get("candidates", []):
        print(f"  {c['model']:<10} {c['n_params']:>5} parameters  fit {c['fit_percent']:7.2f} %")
