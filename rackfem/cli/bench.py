"""``rackfem bench``."""


def cmd_bench(args) -> int:
    from rackfem.campaigns.bench import main

    return main(args.duration, whole_runs=not args.quick, fixed_only=args.fixed_cost)


def register(sub) -> None:
    """Add the subcommand to the CLI."""
    from rackfem.cli.main import positive_float

    p = sub.add_parser("bench", help="wall seconds per simulated second of the reference models, with model sizes")
    p.add_argument("--duration", type=positive_float, default=0.5, help="simulated seconds per case (default 0.5)")
    p.add_argument("--quick", action="store_true",
                   help="only the running-stage cases (skip the marginal and fixed costs of whole runs, several minutes)")
    p.add_argument("--fixed-cost", action="store_true",
                   help="only the fixed cost of a run (process start to the first step of stage 2, warm caches; split into "
                        "start-up, build, stage 1), rigid and full flexible")
    p.set_defaults(func=cmd_bench)
