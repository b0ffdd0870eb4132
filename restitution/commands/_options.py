"""What the sub-commands share: number types, options renamed with their old spellings kept,
and the option decorators several commands use (so every command words them alike)."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

if TYPE_CHECKING:
    from simulate.params import ImpactParams

Decorator = Callable[[Callable[..., Any]], Callable[..., Any]]


class FiniteFloatRange(click.FloatRange):
    """:class:`click.FloatRange` that also refuses ``nan`` and ``inf`` (click accepts them: nan
    compares false with every bound, inf passes a lower one)."""

    name = "float"  # "'abc' is not a valid float."

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> float:
        number = super().convert(value, param, ctx)
        if not math.isfinite(number):
            self.fail(f"{number} is not a finite number.", param, ctx)
        return number

    def _describe_range(self) -> str:
        """The bounds for --help; nothing when there are none (click writes 'x<=None')."""
        return "" if self.min is None and self.max is None else super()._describe_range()


#: A finite number > 0 (rates, scales, physical properties).
POSITIVE = FiniteFloatRange(min=0.0, min_open=True)
#: A finite number >= 0 (film thickness, spreads).
NON_NEGATIVE = FiniteFloatRange(min=0.0)
#: Any finite number (the model checks the range, e.g. a contact angle).
FINITE = FiniteFloatRange()


def deprecation_notice(old: str, new: str) -> None:
    """Say on stderr, in one line, that ``old`` is the former spelling of ``new``."""
    click.echo(f"warning: {old} is deprecated, use {new} (same value)", err=True)


class RenamedOption(click.Option):
    """An option that still answers to its former spellings (``old_names``).

    The old spellings are left out of ``--help``; using one prints :func:`deprecation_notice`
    and gives the value to the option, so that lab scripts written before the rename keep
    working. Giving both spellings is a usage error.
    """

    def __init__(self, *args: Any, old_names: Sequence[str] = (), **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.old_names = tuple(old_names)

    def _old_dest(self, index: int) -> str:
        return f"{self.name}\0old{index}"

    def add_to_parser(self, parser: Any, ctx: click.Context) -> None:
        """Register the option's own names and, under destinations of their own, the old ones."""
        super().add_to_parser(parser, ctx)
        action = "append" if self.multiple else "store"
        for index, old in enumerate(self.old_names):
            parser.add_option(obj=self, opts=[old], dest=self._old_dest(index), action=action,
                              nargs=self.nargs)

    def handle_parse_result(self, ctx: click.Context, opts: Mapping[str, Any],
                            args: list[str]) -> tuple[Any, list[str]]:
        """Move a value given under an old spelling to the option, with the notice."""
        used = [(old, self._old_dest(i)) for i, old in enumerate(self.old_names)
                if self._old_dest(i) in opts]
        if used:
            new = max(self.opts, key=len)  # --jobs, not -j
            names = [old for old, _ in used] + ([new] if self.name in opts else [])
            if len(names) > 1:
                raise click.UsageError(f"{' and '.join(names)} are one option: give {new} once",
                                       ctx=ctx)
            old, dest = used[0]
            if not ctx.resilient_parsing:
                deprecation_notice(old, new)
            opts = {**{k: v for k, v in opts.items() if k != dest}, self.name: opts[dest]}
        return super().handle_parse_result(ctx, opts, args)


def renamed_option(*names: str, old: Sequence[str] = (), **kwargs: Any) -> Decorator:
    """:func:`click.option` of a :class:`RenamedOption` answering also to ``old`` (hidden)."""
    return click.option(*names, cls=RenamedOption, old_names=old, **kwargs)


def stack(*decorators: Decorator) -> Decorator:
    """Apply ``decorators`` so that their options are listed in the order given."""
    def apply(command: Callable[..., Any]) -> Callable[..., Any]:
        for decorator in reversed(decorators):
            command = decorator(command)
        return command
    return apply


def jobs_option(what: str, default: int = 1, old: Sequence[str] = ()) -> Decorator:
    """``-j/--jobs N``: how many local processes share the work (``what`` says of what)."""
    return renamed_option("-j", "--jobs", old=old, type=click.IntRange(min=1), default=default,
                          show_default=True, help=f"{what} in parallel (local processes).")


def progress_option(command: Callable[..., Any]) -> Callable[..., Any]:
    """``--progress/--no-progress``: progress bars on stderr."""
    return click.option("--progress/--no-progress", default=None,
                        help="Progress bars on stderr [default: only when stderr is a "
                             "terminal].")(command)


def out_dir_option(what: str, *, required: bool = True) -> Decorator:
    """``--out DIR``: the output folder; ``what`` lists what goes into it."""
    return click.option("--out", "out_dir", required=required, default=None, metavar="DIR",
                        type=click.Path(file_okay=False, path_type=Path),
                        help=f"Output folder DIR ({what})"
                             + ("." if required else " [default: none, nothing written]."))


def fps_option(default: str) -> Decorator:
    """``--fps HZ``: the camera's frame rate for every recording; ``default`` says where it
    comes from without the option."""
    return click.option("--fps", type=POSITIVE, default=None,
                        help="Camera frame rate in Hz for every recording; overrides headers and "
                             f"sidecars [default: {default}; an AVI/MP4's playback rate is "
                             "never used].")


#: --fps, --mm-per-px and --diameter-mm of the commands that turn pixels into mm (process, run)
scale_options = stack(
    fps_option("the sidecar, experiment.json, conditions.csv or camera header"),
    click.option("--mm-per-px", type=POSITIVE, default=None,
                 help="Image scale in mm per pixel [default: the sidecar / experiment.json, "
                      "else calibrated from the granule diameter]."),
    click.option("--diameter-mm", type=POSITIVE, default=None,
                 help="Granule diameter in mm, for the scale calibration; overrides sidecars "
                      "[default: granule_diameter_mm of the sidecar / experiment.json]."),
)


def params_option(what: str) -> Decorator:
    """``--params FILE``: a model parameter file (simulate, compare, run); ``what`` says what
    it is used for."""
    return click.option("--params", "params_file",
                        type=click.Path(exists=True, dir_okay=False, path_type=Path),
                        default=None, metavar="FILE",
                        help="Model parameter file (fitted_params.json of `wetimpact compare "
                             f"--fit`, or the JSON of `wetimpact simulate --json`) {what} "
                             "[default: the paper's section-6 parameters].")


def load_params_option(path: Path) -> ImpactParams:
    """The parameters of a ``--params`` file; a bad file is a usage error naming it."""
    from simulate.errors import ParamFileError
    from simulate.param_file import load_params_file

    try:
        return load_params_file(path)
    except ParamFileError as exc:
        raise click.BadParameter(str(exc), param_hint="--params") from exc


def fit_names_option(what: str) -> Decorator:
    """``--fit NAME`` (repeatable): open model parameters to fit to the measured e_n."""
    return click.option("--fit", "fit_names", multiple=True, metavar="NAME",
                        help="Fit this open model parameter to the measured e_n by least squares "
                             "(repeatable): cutoff_gap, contact_angle_advancing, "
                             f"contact_angle_receding, rupture_constant; {what} "
                             "[default: none fitted].")


def check_fit_names(names: Sequence[str]) -> tuple[str, ...]:
    """``names`` checked (empty: nothing to fit); a bad one is a usage error."""
    from restitution.condition.model_fit import validate_fit_names

    try:
        return validate_fit_names(names) if names else ()
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="--fit") from exc


def drop_figures_option(command: Callable[..., Any]) -> Callable[..., Any]:
    """``--drop-figures N``: drops per condition drawn over their own simulation."""
    from restitution.condition.compare_run import DEFAULT_DROP_FIGURES

    return click.option("--drop-figures", type=click.IntRange(min=0), default=DEFAULT_DROP_FIGURES,
                        show_default=True,
                        help="Drops per condition drawn as measured x(t), v(x) over their own "
                             "simulation.")(command)
