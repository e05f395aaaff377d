"""Domain decomposition over MPI: each process owns the particles of one box
of a recursive bisection and sees its neighbours' particles near its faces
as image rows.

The flow of a serial step stays as it is (:mod:`smoothflow.model`); what a
process does not own reaches it through the halo (:mod:`smoothflow.halo`):

- the particles are cut into one box per process by recursive coordinate
  bisection: each cut halves the work (:func:`cost`: each particle's
  neighbour count, walls weighted by :data:`WALL_COST`, plus :data:`ROW_COST`) across the axis
  where the fewest particles lie near it (:class:`Boxes`), and the boxes
  are cut anew at a neighbour build when the largest one's work is
  :data:`REBALANCE` times the mean;
- :class:`MPIHalo` makes the image rows: at each neighbour build a process
  sends every other one the rows within reach (support plus Verlet skin) of
  that one's box, and before each pass that reads a field of the
  neighbours the values of those rows (:meth:`MPIHalo.fill`);
- particles change process only at neighbour builds, which all processes
  make together at the start of a step (:meth:`Distributed.before_step`):
  when some particle could otherwise move past half the skin during it;
  a particle then goes to the owner of its box with every array of its
  state and its kept rates (:meth:`Distributed.migrate`);
- the extremes, the time-step limits and the guard's verdict are reduced
  over all processes, so every one takes the same step and a blow-up on
  one stops all with the same diagnosis (:meth:`Distributed.agree`).

A pair sum then adds the same terms as the serial run's in another order:
the states agree to round-off (tested over hundreds of steps).

References
----------
PySPH's ``pysph/parallel`` (Zoltan); S. Plimpton, "Fast parallel algorithms
for short-range molecular dynamics", J. Comput. Phys. 117 (1995) 1.
"""

from __future__ import annotations

import copy
import os
import sys
import time

import numpy as np

from ._core.update import pack_rows, unpack_rows
from .guard import BlowUp
from .halo import Halo, PeriodicImages
from .timing import Stopwatch

#: seconds without a step ending after which a process aborts them all
#: (:class:`Watchdog`): far above any step of a run that fits a cluster job
TIMEOUT = 600.0
#: the exit code of a run aborted by the :class:`Watchdog`
EXIT_TIMEOUT = 4
#: the groups of a model's state with one row per particle
ROW_GROUPS = ("particles", "rates")
#: rebalance the boxes at a neighbour build when the largest work is this
#: many times the mean
REBALANCE = 1.1
#: the bins per support radius of the cost histogram the cuts come from
BINS_PER_SUPPORT = 4
#: the work of a wall particle per listed (fluid) neighbour relative to a
#: fluid particle's: two wall-pressure sums a step (one per evaluation)
#: against a fluid particle's velocity-gradient and momentum passes (3D
#: bench case, one thread, timed pass by pass: 48-51 ns per wall pair, 34-36
#: ns per fluid pair, a step)
WALL_COST = 1.4
#: the work of any particle's row in fluid neighbours' worth: the rest of a
#: step (neighbour builds, equation of state, updates, checks) per row, in
#: the same runs 7.3-8.1 fluid pairs' worth (the neighbour stage alone
#: 3.3-3.9)
ROW_COST = 8.0
#: the first cut's weight of a wall particle, before any neighbour list (a
#: fluid particle's is 1): a wall particle's counted work relative to a
#: fluid one's on the 3D bench case (15.9 against 129.7)
WALL_SHARE = 0.12
#: how the work of each particle is reckoned (:func:`distribute`): its
#: counted :func:`cost` alone (the default: the same cuts in every run, so
#: the same round-off), or scaled by its process's measured busy time per
#: step (:meth:`Distributed.work`)
BALANCES = ("counted", "timed")
#: the steps a process's busy time is measured over before it counts
TIMED_STEPS = 20


def cost(pa, nbrs=None) -> np.ndarray:
    """Each particle's share of a step's work, counted: its neighbour count
    at the last build of the list ``nbrs`` (:attr:`.CellList.counts`, which
    follows a reordering; the pair passes' work: a particle at a free
    surface or in a thin jet has half the neighbours of one in the bulk),
    times 1 for fluid and :data:`WALL_COST` for a wall particle (whose row
    lists its fluid neighbours), plus :data:`ROW_COST`; without a list of
    these rows (the first cut), 1 for fluid and :data:`WALL_SHARE` for a
    wall particle."""
    counts = getattr(nbrs, "counts", None)  # (in the rows' order since a reordering)
    if counts is None or counts.shape[0] != pa.n:
        return np.where(pa.fluid, 1.0, WALL_SHARE)
    return np.where(pa.fluid, 1.0, WALL_COST) * counts + ROW_COST


#: environment variables in which MPI launchers pass the process count:
#: MPICH's hydra (and ``srun --mpi=pmi2``), Open MPI's mpirun
SIZE_VARIABLES = ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE")


def launched() -> int:
    """The process count an MPI launcher started this process among (1
    without one), from its environment; mpi4py is not imported."""
    for name in SIZE_VARIABLES:
        if os.environ.get(name, "").isdigit():
            return int(os.environ[name])
    return 1


def world():
    """``MPI.COMM_WORLD`` (raises ImportError naming the extra to install
    where mpi4py is missing)."""
    try:
        from mpi4py import MPI
    except ImportError:
        raise ImportError(
            "several processes need mpi4py and an MPI library: pip install 'smoothflow[mpi]'"
        ) from None
    return MPI.COMM_WORLD


def _cut(comm, xa: np.ndarray, cost: np.ndarray, fraction: float, bin_width: float) -> float:
    """Where along one axis the given ``fraction`` of the cost of all
    processes' coordinates ``xa`` lies, from a histogram of bins
    ``bin_width`` wide over their extent (summed over the processes): the
    bin edge whose share is nearest the fraction (a layer of particles lies
    in one bin, so the cut can miss by up to half a layer's cost)."""
    from mpi4py import MPI

    lo = comm.allreduce(float(xa.min(initial=np.inf)), op=MPI.MIN)
    hi = comm.allreduce(float(xa.max(initial=-np.inf)), op=MPI.MAX)
    if not lo < hi:
        return lo if np.isfinite(lo) else 0.0
    nbins = max(int(np.ceil((hi - lo) / bin_width)), 1)
    edges = np.linspace(lo, hi, nbins + 1)
    total = np.cumsum(comm.allreduce(np.histogram(xa, bins=edges, weights=cost)[0]))
    target = fraction * total[-1]
    k = min(int(np.searchsorted(total, target, side="left")), nbins - 1)
    # the edge after bin k (the first to reach the target) or before it, whichever is nearer
    before = total[k - 1] if k > 0 else 0.0
    return float(edges[k] if target - before < total[k] - target else edges[k + 1])


class Boxes:
    """Process q owns the positions in its box, ``lo[q] <= x < hi[q]`` (the
    outer faces at infinity): a recursive coordinate bisection, which tiles
    space."""

    def __init__(self, lo: np.ndarray, hi: np.ndarray):
        self.lo = np.asarray(lo, float)
        self.hi = np.asarray(hi, float)

    @classmethod
    def balanced(cls, comm, x, cost, width: float, bin_width: float) -> Boxes:
        """Bisect the particles (all processes' positions ``x``, each its
        work ``cost``) recursively: a box shared by k processes is cut in
        two holding the work of ``k // 2`` and ``k - k // 2`` of them, across
        the axis where the fewest particles lie within ``width`` of the cut
        (the smallest halo). Every process calls it alike (collective)."""
        size, dim = comm.Get_size(), x.shape[1]
        lo, hi = np.full((size, dim), -np.inf), np.full((size, dim), np.inf)

        def split(first: int, count: int, box_lo: np.ndarray, box_hi: np.ndarray) -> None:
            if count == 1:
                lo[first], hi[first] = box_lo, box_hi
                return
            inside = np.all((x >= box_lo) & (x < box_hi), axis=1)
            xi, ci, left = x[inside], cost[inside], count // 2
            best = None
            for a in range(dim):
                cut = _cut(comm, xi[:, a], ci, left / count, bin_width)
                near = comm.allreduce(int((np.abs(xi[:, a] - cut) < width).sum()))
                if best is None or near < best[0]:
                    best = (near, a, cut)
            _, a, cut = best
            left_hi, right_lo = box_hi.copy(), box_lo.copy()
            left_hi[a] = right_lo[a] = cut
            split(first, left, box_lo, left_hi)
            split(first + left, count - left, right_lo, box_hi)

        split(0, size, lo[0].copy(), hi[0].copy())
        return cls(lo, hi)

    def near(self, x: np.ndarray, q: int, width: float) -> np.ndarray:
        """Whether each position lies within ``width`` of box q (or in it)."""
        return np.all((x >= self.lo[q] - width) & (x < self.hi[q] + width), axis=1)

    def owner(self, x: np.ndarray) -> np.ndarray:
        """The process owning each position (N,)."""
        owner = np.zeros(x.shape[0], np.int64)
        for q in range(1, self.lo.shape[0]):
            owner[np.all((x >= self.lo[q]) & (x < self.hi[q]), axis=1)] = q
        return owner


class MPIHalo(Halo):
    """Image rows from every process (itself included across periodic
    faces): the rows, and on periodic axes their images shifted by the box
    length (:class:`~smoothflow.halo.PeriodicImages`), that lie within
    ``width`` of the receiving process's box; in process order."""

    collective = True

    def __init__(self, comm, boxes: Boxes, width: float, domain):
        super().__init__()
        self.comm = comm
        self.boxes = boxes
        self.width = float(width)
        self.periodic = PeriodicImages(domain, width) if any(domain.periodic) else None
        #: a :class:`~smoothflow.timing.Stopwatch` timing the exchanges (``halo``)
        self.clock = Stopwatch()
        self._send: list[np.ndarray] = []  # per process: the candidate rows it gets
        self._rows = np.zeros(0, np.int64)
        self._sent = np.zeros(0, np.int64)  # image rows sent to each process, got from each
        self._got = np.zeros(0, np.int64)
        self._take = np.zeros(0, np.int64)
        self._src = np.zeros(0, np.int64)
        self._shift = np.zeros((0, domain.dim))
        self._shift_rows = self._shift
        self._words = None  # the kept buffers of fill_all
        self._n = 0
        self._m = 0

    @property
    def n_images(self) -> int:
        return self._m

    @property
    def sources(self) -> np.ndarray:
        """Not defined over processes: an image is another process's row.
        The one solve that iterates over image values (the implicit viscous
        solve) exchanges them instead
        (:func:`~smoothflow.physics.viscosity.distributed_cg`)."""
        raise RuntimeError(
            "an image is another process's row: exchange image values with fill() instead"
        )

    def select(self, x: np.ndarray) -> None:
        comm, boxes = self.comm, self.boxes
        rank, size = comm.Get_rank(), comm.Get_size()
        n, dim = x.shape
        self._src, self._shift = np.arange(n), np.zeros((n, dim))
        if self.periodic is not None:  # the candidates: own rows and their periodic images
            self.periodic.select(x)
            self._src = np.concatenate([self._src, self.periodic._src])
            self._shift = np.concatenate([self._shift, self.periodic._shift])
        pos = x[self._src] + self._shift
        own = np.arange(self._src.shape[0]) < n
        self._send = [
            np.flatnonzero(boxes.near(pos, q, self.width) & ~(own & (q == rank)))
            for q in range(size)
        ]
        self._n = n
        self._static.clear()
        self._rows = np.concatenate(self._send)  # what this process sends, by process
        self._take = self._src[self._rows]  # the owned rows these copy
        self._shift_rows = self._shift[self._rows]
        self._sent = np.array([k.size for k in self._send])
        self._got = np.empty_like(self._sent)
        with self.clock("halo"):
            comm.Alltoall(self._sent, self._got)
        self._m = int(self._got.sum())

    def fill(self, name: str, a: np.ndarray) -> None:
        self.fill_all({name: a})

    def fill_all(self, fields: dict[str, np.ndarray]) -> None:
        """Every field's image rows in one exchange (every process takes
        part, with the same names): each field's rows packed side by side
        into one buffer of 8-byte words by compiled loops (a field of
        smaller items, the particle kinds at a build, as bytes in whole
        words), unpacked into the image rows (five fields' 1,620 image rows
        on the 3D bench case, two processes, alternating: 191-222 us a fill
        against 380-459 us with numpy's indexing and concatenation)."""
        if not fields:
            return
        n = self._n
        for name, a in fields.items():
            self._check_rows(name, a, n)
        rows, cols = _word_rows(fields.values())
        out, into = self._buffers_of(cols[-1])
        _pack(rows, cols, self._take, out)
        if "x" in fields:  # an image across a periodic face: shifted by the box length
            col = cols[list(fields).index("x")]
            out[:, col : col + self._shift_rows.shape[1]].view(np.float64)[:] += self._shift_rows
        with self.clock("halo"):
            self.comm.Alltoallv([out, self._sent * out.shape[1]], [into, self._got * out.shape[1]])
        _unpack(into, rows, cols, n)

    def _buffers_of(self, width: int) -> tuple[np.ndarray, np.ndarray]:
        """The send and receive buffers of :meth:`fill_all` for rows of
        ``width`` words, views of two kept ones grown as needed (fresh
        buffers of this size cost more in first touches than the copies)."""
        k, m = self._take.size * width, self._m * width
        if self._words is None or self._words[0].size < k or self._words[1].size < m:
            self._words = (np.empty(2 * k, np.uint64), np.empty(2 * m, np.uint64))
        out, into = self._words
        return out[:k].reshape(-1, width), into[:m].reshape(-1, width)


class Distributed:
    """A model's particles spread over the processes of ``comm``
    (:func:`distribute` makes it)."""

    def __init__(self, comm, model, boxes: Boxes, balance: str = "counted"):
        self.comm = comm
        self.boxes = boxes
        self.model = model
        self.balance = balance
        self.migrations = 0
        self.rebalances = 0
        # this process's busy seconds and steps since the last cut (timed balance),
        # and the clock's readings they were last counted from
        self._busy, self._steps, self._read = 0.0, 0, None
        # the imbalance of the work that the last rebalance left (None: not seen
        # yet; the first cut, made without neighbour counts, sets no floor)
        self._left = 1.0
        # the step and particles that :meth:`before_step` last readied, and
        # the neighbour build it last made
        self._ready = (None, None)
        self._built = None
        self._bin = model.scheme.support / BINS_PER_SUPPORT
        self.rank = comm.Get_rank()
        #: the :class:`Watchdog` that a step ending resets (None: none)
        self.watchdog = None
        from mpi4py import MPI

        self._mpi = MPI

    # ------------------------------------------------------------ reductions
    def reduce(self, values, op: str) -> np.ndarray:
        """The element-wise ``op`` (``MAX``, ``MIN``, ``SUM``) of ``values``
        over the processes, as floats."""
        mine = np.asarray(values, float)
        out = np.empty_like(mine)
        with self.model.clock("reduce"):
            self.comm.Allreduce(mine, out, op=getattr(self._mpi, op))
        return out

    def sum(self, value):
        """``value`` (a number or an array, element-wise) summed over the processes."""
        return self.comm.allreduce(value)

    def any(self, flag: bool) -> bool:
        return bool(self.reduce([flag], "MAX")[0])

    def all(self, flag: bool) -> bool:
        return bool(self.reduce([flag], "MIN")[0])

    def max_each(self, values) -> list[float]:
        """Each of ``values``, the largest over the processes (one reduction)."""
        return self.reduce(values, "MAX").tolist()

    def min_each(self, limits: dict[str, float]) -> dict[str, float]:
        """Each time-step limit, the smallest over the processes (one
        reduction)."""
        return dict(zip(limits, self.reduce(list(limits.values()), "MIN").tolist()))

    def extremes(self, local: tuple) -> tuple:
        """:meth:`Model.extremes` over all processes: the largest speed,
        acceleration and density error, the kinetic energy and particles
        outside summed (in process order, the same on every process), from
        one gather."""
        u, a, err, ke, finite, outside = local
        mine = np.array([u, a, err, not finite, ke, outside], float)
        every = np.empty((self.comm.Get_size(), mine.size))
        with self.model.clock("reduce"):
            self.comm.Allgather(mine, every)
        u, a, err, broken = every[:, :4].max(0).tolist()
        ke, outside = every[:, 4:].sum(0).tolist()
        return u, a, err, ke, not broken, int(outside)

    def agree(self, fn):
        """``fn()``, with a :class:`~smoothflow.guard.BlowUp` on any process
        raised on every one: the diagnosis of the first that failed."""
        try:
            out, failed = fn(), None
        except BlowUp as exc:
            out, failed = None, exc
        if not self.any(failed is not None):
            return out
        seen = self.comm.allgather(
            None
            if failed is None
            else (str(failed), failed.check, failed.t, failed.step, failed.ids)
        )
        for rank, f in enumerate(seen):
            if f is not None:
                text, check, t, step, ids = f
                raise BlowUp(f"{text}\n(on process {rank} of {len(seen)})", check, t, step, ids)
        return out

    # ------------------------------------------------------------- migration
    def before_step(self, dt: float) -> None:
        """Build the neighbour lists anew on every process, moving particles
        to their boxes' owners first, unless every list stays valid through
        a step of ``dt`` (the drift moves a particle at most ``dt (|u| + dt
        |a|)``). Boxes and lists are those of the positions the step drifts
        the particles to (:meth:`Model.drifted`), where a run on one
        process, which rebuilds once a list has fallen invalid, builds its
        list: as many builds (42 in the first 400 steps of the 3D bench
        case, against 49 with lists of the positions before the drift).
        Should a list still fall invalid within the step (a wall collision
        moving a particle further), every process builds anew
        there without moving particles (:meth:`Model.update_neighbours`
        agrees on it), which the halo's width allows for the rest of that
        step (a particle is then about half the skin outside its box, and
        the pairs that can close in within one step are listed); the next
        step moves them and builds again. Once a step: a second
        call for the same step and particles (:meth:`Model.time_levels`
        readies the step before the levels are made) returns at once."""
        model = self.model
        if self._ready[0] == model.steps and self._ready[1] is model.particles:
            return
        if self.watchdog is not None:
            self.watchdog.reset()
        self._count_busy()
        nbrs, pa = model.neighbours, model.particles
        rows = model.extremes_rows  # |u|^2, |a|^2 of this state (the step's diagnosis)
        drift = dt * (
            np.sqrt(rows[:, 0].max(initial=0.0)) + dt * np.sqrt(rows[:, 1].max(initial=0.0))
        )
        # (a list built within a step, without moving particles, is not kept past it)
        fresh = nbrs.builds == self._built
        if not self.all(fresh and nbrs.moved(pa.x) + drift < 0.5 * nbrs.skin):
            with model.clock("migrate"):
                self.migrate(dt)
            model.update_neighbours(ahead=dt)
            self._built = nbrs.builds
        self._ready = (model.steps, model.particles)

    def migrate(self, ahead: float = 0.0) -> None:
        """Send every particle outside this process's box, with its kept
        rates, to the owner of its box (the boxes balanced anew first when
        the largest work is :data:`REBALANCE` times the mean and more than
        2 % above what the last cut left: a cut falls between layers of
        particles, so a few processes may not get closer); the model goes on
        from the rows it then owns (:meth:`Model.restore_own`), or, where no
        particle changes process, from the rows it has (the lists built
        anew). With ``ahead``, a particle's box is that of where a step of
        that length drifts it (:meth:`Model.drifted`)."""
        model, comm = self.model, self.comm
        work = self.work()
        loads = comm.allgather(float(work.sum()))
        imbalance = max(loads) / max(np.mean(loads), 1e-300)
        if self._left is None:  # the first migration since a cut: what it left
            self._left = imbalance
        if imbalance > max(REBALANCE, 1.02 * self._left):
            self.rebalance(work)
        model.wrap(model.particles.x)  # owned by the box of its position in the domain
        owner = self.boxes.owner(model.drifted(ahead) if ahead else model.particles.x)
        leaving = owner != self.rank
        if not self.any(leaving.any()):
            model.neighbours.invalidate()
            return
        groups, attrs = model.own_state()
        names = [(g, k) for g in ROW_GROUPS if g in groups for k in groups[g]]
        moved = {g: {} for g, _ in names}
        for (g, k), a in zip(names, send_rows(comm, [groups[g][k] for g, k in names], owner)):
            moved[g][k] = a
        moved.update((g, a) for g, a in groups.items() if g.startswith("term_"))  # (not per row)
        model.restore_own(moved, attrs)
        self.migrations += 1

    def _count_busy(self) -> None:
        """Add the seconds of this process's steps since the last call that
        it spent outside exchanges and reductions (the model's clock:
        ``step`` less ``halo`` and ``reduce``) to the timed balance's count."""
        s = self.model.clock.seconds
        read = (s.get("step", 0.0) - s.get("halo", 0.0) - s.get("reduce", 0.0), s.get("step", 0.0))
        last, self._read = self._read, read
        if last is not None and read[1] > last[1]:  # (a clock reset starts anew)
            self._busy += read[0] - last[0]
            self._steps += 1

    def work(self) -> np.ndarray:
        """Each owned particle's share of a step's work: its counted
        :func:`cost`, with the timed balance scaled so that this process's
        total is its measured busy milliseconds per step (once every process
        has :data:`TIMED_STEPS` since the last cut): a process whose rows
        cost more than counted (more walls, a slower core) then gives up
        particles, whatever the reason."""
        counted = cost(self.model.particles, self.model.neighbours)
        timed = self.balance == "timed" and self._steps >= TIMED_STEPS
        if not timed or counted.sum() <= 0.0:
            return counted
        return counted * (self.busy_ms_per_step / counted.sum())

    @property
    def busy_ms_per_step(self) -> float:
        """This process's milliseconds per step outside exchanges and
        reductions since the last cut (NaN before a step is counted)."""
        return 1e3 * self._busy / self._steps if self._steps else float("nan")

    def rebalance(self, work: np.ndarray | None = None) -> None:
        """Cut the boxes anew for the owned particles' ``work`` (default
        :meth:`work`), and start the busy-time count again."""
        pa = self.model.particles
        nbrs = self.model.neighbours
        work = self.work() if work is None else work
        new = Boxes.balanced(self.comm, pa.x, work, nbrs.radius, self._bin)
        self.boxes.lo[:], self.boxes.hi[:] = new.lo, new.hi  # the halo holds the same Boxes
        self.rebalances += 1
        self._busy, self._steps = 0.0, 0
        self._left = None

    # ----------------------------------------------------------- whole state
    def gather(self, groups: dict) -> dict:
        """The whole state from every process's :meth:`Model.own_state`
        ``groups``, on every process: the per-particle groups joined and
        sorted by id (the order of a run on one process; no neighbour list,
        which each process builds for its own rows)."""
        if self.watchdog is not None:
            self.watchdog.reset()
        ids = np.concatenate(self.comm.allgather(groups["particles"]["id"]))
        order = np.argsort(ids, kind="stable")
        out = {
            g: {k: np.concatenate(self.comm.allgather(a))[order] for k, a in groups[g].items()}
            for g in ROW_GROUPS
            if g in groups
        }
        return {**{g: a for g, a in groups.items() if g.startswith("term_")}, **out}

    def whole_particles(self):
        """Every process's particles (their snapshot fields), sorted by id,
        with positions in the box on periodic axes."""
        from .particles import Particles

        model = self.model
        whole = Particles(
            **self.gather({"particles": model.particles.arrays("snapshot")})["particles"]
        )
        model.wrap(whole.x)  # positions in the box, as a snapshot shows them
        return whole

    def view(self, sim) -> WholeView:
        """What a measurement sees of ``sim`` (every process calls it)."""
        pa = self.model.particles
        own = {"particles": {"id": pa.id, "w_sum": self.model.work.w_sum}}
        w_sum = self.gather(own)["particles"]["w_sum"]
        return WholeView(sim, self.whole_particles(), w_sum, self.sum(sim.stats.collisions))

    def on_first(self, fn):
        """``fn(sim)`` made a callback that every process calls and the
        first runs, with the :meth:`view` of the whole run."""

        def call(sim):
            seen = self.view(sim)
            if self.rank == 0:
                fn(seen)

        return call

    def share(self, groups: dict) -> dict:
        """This process's rows (its box's) of a whole state ``groups``."""
        x = np.array(groups["particles"]["x"], float)
        self.model.wrap(x)
        mine = self.boxes.owner(x) == self.comm.Get_rank()
        return {
            g: {k: np.asarray(a)[mine] for k, a in groups[g].items()}
            for g in ROW_GROUPS
            if g in groups
        }


def send_rows(comm, arrays: list[np.ndarray], owner: np.ndarray) -> list[np.ndarray]:
    """Each of ``arrays`` (the same rows, C-contiguous) with its rows whose
    ``owner`` is another process sent there and those other processes sent
    here appended after the rows that stay (in process order, each in its
    sender's order): one exchange of the rows' words for all the arrays,
    every process taking part (collective)."""
    rank, size = comm.Get_rank(), comm.Get_size()
    go = np.flatnonzero(owner != rank)
    go = go[np.argsort(owner[go], kind="stable")]  # by destination
    sent = np.bincount(owner[go], minlength=size)
    got = np.empty_like(sent)
    comm.Alltoall(sent, got)
    rows, cols = _word_rows(arrays)
    out = np.empty((go.size, cols[-1]), np.uint64)
    _pack(rows, cols, go, out)
    into = np.empty((int(got.sum()), cols[-1]), np.uint64)
    comm.Alltoallv([out, sent * cols[-1]], [into, got * cols[-1]])
    stay = owner == rank
    kept = int(stay.sum())
    result = [np.empty((kept + into.shape[0], *a.shape[1:]), a.dtype) for a in arrays]
    for a, r in zip(arrays, result):
        r[:kept] = a[stay]
    _unpack(into, _word_rows(result)[0], cols, kept)
    return result


def _word_rows(arrays) -> tuple[list[np.ndarray], list[int]]:
    """Each of ``arrays`` (C-contiguous) as rows of 8-byte words (of bytes,
    for smaller items), and the first column of each in a buffer of all of
    them side by side, in whole words (the last: the buffer's width)."""
    rows, cols = [], [0]
    for a in arrays:
        unit = np.uint64 if a.itemsize == 8 else np.uint8
        width = a.itemsize * int(np.prod(a.shape[1:], dtype=np.int64)) // np.dtype(unit).itemsize
        r = a.view(unit).reshape(a.shape[0], width)  # (with no rows too)
        rows.append(r)
        cols.append(cols[-1] + -(-r.shape[1] * r.itemsize // 8))
    return rows, cols


def _pack(rows: list[np.ndarray], cols: list[int], take: np.ndarray, out: np.ndarray) -> None:
    """``out``'s rows (words) from the rows ``take`` of each of ``rows``
    (:func:`_word_rows`), side by side."""
    for r, col in zip(rows, cols):
        pack_rows(r, take, out if r.itemsize == 8 else out.view(np.uint8), col * 8 // r.itemsize)


def _unpack(into: np.ndarray, rows: list[np.ndarray], cols: list[int], n: int) -> None:
    """:func:`_pack` undone: ``into``'s rows into the rows from ``n`` on of
    each of ``rows``."""
    for r, col in zip(rows, cols):
        i = into if r.itemsize == 8 else into.view(np.uint8)
        unpack_rows(i, col * 8 // r.itemsize, r, n)


class Watchdog:
    """Aborts every process (``comm.Abort``) when, armed, :meth:`reset` has
    not been called for ``timeout`` seconds: a process waiting in an
    exchange for one that died or hangs would otherwise wait forever. It
    prints which process gave up, after how long, and why, first. Each step
    and each gathering of the whole state resets and arms it; the end of a
    run disarms it (:meth:`Simulation.run`)."""

    def __init__(self, comm, timeout: float):
        import threading

        self.comm, self.timeout = comm, float(timeout)
        self._last = time.monotonic()
        self.armed = False
        self._thread = threading.Thread(target=self._watch, daemon=True, name="smoothflow-watchdog")
        self._thread.start()

    def reset(self) -> None:
        self._last = time.monotonic()
        self.armed = True

    def _watch(self) -> None:
        while True:
            time.sleep(min(1.0, self.timeout / 4))
            idle = time.monotonic() - self._last
            if self.armed and idle > self.timeout:
                print(
                    f"smoothflow: process {self.comm.Get_rank()} of {self.comm.Get_size()}: no step "
                    f"ended for {idle:.0f} s (timeout {self.timeout:g} s): another process died or "
                    "hangs; aborting every process",
                    file=sys.stderr,
                    flush=True,
                )
                # time for mpiexec to forward the line before the abort tears the pipes down
                time.sleep(1.0)
                self.comm.Abort(EXIT_TIMEOUT)


class WholeView:
    """A simulation as a measurement sees it over several processes: every
    particle (sorted by id), their kernel sums and the collisions of all;
    anything else is the simulation's own."""

    def __init__(self, sim, particles, w_sum, collisions: int):
        self._sim = sim
        self.particles = particles
        self.model = copy.copy(sim.model)
        self.model.particles = particles
        self.model.work = copy.copy(sim.model.work)
        self.model.work.w_sum = w_sum
        self.stats = copy.copy(sim.stats)
        self.stats.collisions = collisions

    def __getattr__(self, name):
        return getattr(self._sim, name)


def refusals(sim) -> list[str]:
    """What a run over several processes does not do yet, found in ``sim``."""
    if sim.model.neighbours.skin <= 0:
        return ["skin = 0 (particles change process at neighbour builds of a Verlet list)"]
    return []


def distribute(sim, comm, timeout: float = TIMEOUT, balance: str = "counted"):
    """Spread a simulation built alike on every process of ``comm`` (the same
    case and parameters) over them: each keeps the particles of its box
    (:class:`Boxes`, a recursive bisection balanced by work) and
    sees the others' through an :class:`MPIHalo`; the measurements sample
    every particle and the first process writes them, the snapshots and
    the checkpoints (as a run on one process would). A process whose step
    has not ended ``timeout`` seconds after its last (another process died
    or hangs) aborts them all, saying so (:class:`Watchdog`; 0: never).
    ``balance`` (:data:`BALANCES`) is how the cuts weigh the particles
    (:meth:`Distributed.work`). Returns ``sim``. Raises ValueError naming
    what a distributed run does not do yet, or a bad ``balance``."""
    from .measure import Forces

    if balance not in BALANCES:
        raise ValueError(f"balance = {balance!r}: allowed: {', '.join(BALANCES)}")
    if why := refusals(sim):
        raise ValueError("with several processes: not yet with " + "; ".join(why))
    model, size, rank = sim.model, comm.Get_size(), comm.Get_rank()
    pa, width = model.particles, model.neighbours.radius
    bin_width = model.scheme.support / BINS_PER_SUPPORT
    # every process holds every particle here: each counts its share once
    share = pa.id % size == rank
    boxes = Boxes.balanced(comm, pa.x[share], cost(pa)[share], width, bin_width)
    groups, attrs = model.state()
    model.neighbours.halo = MPIHalo(comm, boxes, width, model.domain)
    model.neighbours.halo.clock = model.clock
    par = model.parallel = Distributed(comm, model, boxes, balance)
    if timeout > 0:
        par.watchdog = Watchdog(comm, timeout)
    model.restore(groups, attrs)
    for name, m in sim.measures.items():  # sampled over every particle, written by the first
        if not isinstance(m, Forces):  # which sum over each process's own pairs
            for k in sim.measure_callbacks.get(name, ()):
                sim.callbacks[k].fn = par.on_first(sim.callbacks[k].fn)
        if rank != 0:
            m.path = None
    return sim
