"""The report as data: blocks a section returns (headings, text, figures, tables, lists),
rendered to Markdown and to self-contained HTML by :mod:`.markdown` and :mod:`.html`, and
the context a section computes in (parameters, scale, output folder, differences found).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Union

from flexrbo_ros.optimisation.settings import OptimiserSettings

from .paper_values import TABLE2_SAMPLES

_OPTIMISER = OptimiserSettings()


@dataclass(frozen=True)
class Heading:
    text: str
    level: int = 2  #: 1 the report's title, 2 a section, 3 a part of one


@dataclass(frozen=True)
class Text:
    """A paragraph; `backticks` mark code or file names."""

    text: str


@dataclass(frozen=True)
class Figure:
    file: str  #: PNG file name, relative to the report's folder
    caption: str


@dataclass(frozen=True)
class Table:
    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    caption: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "header", tuple(str(h) for h in self.header))
        object.__setattr__(self, "rows", tuple(tuple(str(c) for c in r) for r in self.rows))
        bad = [r for r in self.rows if len(r) != len(self.header)]
        if bad:
            raise ValueError(f"table {self.caption!r}: a row has {len(bad[0])} cells for {len(self.header)} columns")


@dataclass(frozen=True)
class Items:
    """A bulleted list."""

    items: tuple[str, ...]


Block = Union[Heading, Text, Figure, Table, Items]


@dataclass(frozen=True)
class Difference:
    """One result where this model and the paper differ, and why (the report's last table)."""

    result: str
    paper: str
    ours: str
    why: str


@dataclass(frozen=True)
class Scale:
    """How much the report computes: the optimiser's population and generations, the MCS
    samples of Table 2, the optimiser's seed; ``quick`` also coarsens the grids of Fig. 8."""

    quick: bool
    population: int
    generations: int
    mcs_samples: int
    seed: int = 1

    @classmethod
    def of(cls, quick: bool, *, population: int | None = None, generations: int | None = None,
           mcs_samples: int | None = None, seed: int = 1) -> "Scale":
        """The paper's scale (or the quick one), with any value given replacing its default."""
        d = QUICK_SCALE if quick else PAPER_SCALE
        return cls(quick, population or d["population"], generations or d["generations"],
                   mcs_samples or d["mcs_samples"], seed)

    @property
    def name(self) -> str:
        return "quick (reduced)" if self.quick else "paper"


#: the paper's scale: the optimiser's defaults (population 45, 100 generations, Sect. 4.4)
#: and Table 2's samples
PAPER_SCALE = {"population": _OPTIMISER.population, "generations": _OPTIMISER.generations,
               "mcs_samples": TABLE2_SAMPLES}
#: minutes instead of a quarter of an hour
QUICK_SCALE = {"population": 20, "generations": 20, "mcs_samples": 3000}


def _quiet(line: str) -> None:
    pass


@dataclass
class Context:
    """What a section computes with, and what it leaves for the report's closing parts."""

    out: Path
    params: object  #: ManipulatorParameters
    scale: Scale
    note: Callable[[str], None] = _quiet  #: progress lines (the CLI prints them on stderr)
    differences: list[Difference] = field(default_factory=list)
    runs: object = None  #: the optimisation runs computed ahead (:class:`.runs.RunPool`), if any

    def figure(self, fig, name: str, caption: str) -> Figure:
        """Save a matplotlib figure as ``out/name`` and return its block."""
        from flexrbo_ros.plotting import save_png

        save_png(fig, self.out / name)
        return Figure(name, caption)

    def differs(self, result: str, paper: str, ours: str, why: str) -> None:
        self.differences.append(Difference(result, paper, ours, why))
