"""`atlasjax export-mjcf`: write the roller-level MuJoCo model (MJCF) of a platform.

Without arguments: the thesis' chapter-4 Atlas platform (40° elevation, standard wheels:
R = 1.22 m, r_b = 7.58 cm, 14 rollers, η = 0.4485, M_s = 5 kg; `aj.thesis_atlas_params`).
`--config` takes the same TOML file as every command (docs/config.md); only its platform
tables are used here. `--contact compliant` writes the platform's contact stiffness and
damping into the contacts (docs/validation.md). The model conventions are those of
`atlasjax._export.mjcf` (docs/validation.md).
"""

from __future__ import annotations

from pathlib import Path

from .._config.platform import load_config
from .._errors import ConfigError
from .._export.mjcf import CONTACT_MODELS, to_mjcf_with_info
from .._params import thesis_atlas_params
from ._output import dump_json


def register(sub):
    p = sub.add_parser(
        "export-mjcf",
        help="write a roller-level MuJoCo model (MJCF) of a platform",
        description="Write a roller-level MuJoCo model of a platform: the sphere as a free "
        "body, velocity-driven hubs, passive rollers with their real shape (docs/"
        "validation.md). Without arguments: the thesis' Atlas platform (40°, 14 rollers, "
        "eta = 0.4485). Load it with mujoco.MjModel.from_xml_path.",
    )
    p.add_argument(
        "--config",
        default=None,
        metavar="FILE.toml",
        help="platform config, the schema of `atlasjax simulate` (docs/config.md)",
    )
    p.add_argument("--out", default="atlas_platform.xml", metavar="FILE.xml", help="output file")
    p.add_argument(
        "--timestep", type=float, default=2.0e-4, metavar="S", help="MuJoCo time step [s]"
    )
    p.add_argument(
        "--contact-timeconst",
        type=float,
        default=1.0e-3,
        metavar="S",
        help="contact solref time constant [s] (>= 2 time steps)",
    )
    p.add_argument(
        "--contact",
        choices=CONTACT_MODELS,
        default="stiff",
        help="sphere-roller contacts: 'stiff' (default, the geometric contact of `atlasjax "
        "validate`) or 'compliant' (the platform's contact stiffness K and damping C along "
        "each normal; needs a platform with non-rigid contacts)",
    )
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(func=run)


def run(args) -> int:
    if args.config is not None:
        params = load_config(args.config).params
        source = args.config
    else:
        params = thesis_atlas_params()
        source = "built-in thesis Atlas platform (40°, standard wheels)"
    try:
        xml, info = to_mjcf_with_info(
            params,
            timestep=args.timestep,
            contact_timeconst=args.contact_timeconst,
            contact=args.contact,
        )
    except ValueError as e:
        msg = str(e).replace("`timestep`", "`--timestep`")
        msg = msg.replace("`contact_timeconst`", "`--contact-timeconst`")
        msg = msg.replace("`contact='compliant'`", "`--contact compliant`")
        raise ConfigError(msg) from e
    out = Path(args.out)
    if out.parent and not out.parent.exists():
        out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(xml)
    summary = {
        "out": str(out),
        "source": source,
        "num_wheels": params.num_wheels,
        "rollers_per_wheel": [len(r) for r in info.roller_names],
        "facets": info.facets,
        "facet_error_bound_m": info.facet_error,
        "gap_depth_m": info.depth,
        "gravity_m_per_s2": info.gravity,
        "sphere_load_n": info.load,
        "timestep_s": args.timestep,
        "contact_timeconst_s": args.contact_timeconst,
        "contact": args.contact,
        "contact_solref": info.contact_solref,
    }
    if args.json:
        print(dump_json(summary))
    else:
        print(
            f"wrote {out} ({params.num_wheels} wheels, "
            f"{sum(summary['rollers_per_wheel'])} rollers) from {source}"
        )
    return 0
