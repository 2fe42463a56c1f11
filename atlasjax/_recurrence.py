"""The fine-step vibration recurrence in blocked form (exact; no sequential loop per step).

The vibration model discretised exactly (`_vibration.discretise`, in the simulator's "Z
form") is the linear time-invariant recurrence

    Z_{j+1} = Φ Z_j + g_j,        y_{j+1} = C Z_{j+1}

over the fine steps j of a run. Unrolled over a block of B steps from its start state S,

    Z_{j+1} = Φ^{j+1} S + Σ_{i ≤ j} Φ^{j−i} g_i,     j = 0..B−1,

which is one matrix product of the block's stacked inputs (B·N) with a block lower-
triangular Toeplitz matrix of powers of Φ, plus one product of S with the stacked powers.
The block-start states obey the same recurrence with A = Φ^B, S_{b+1} = A S_b + E_b, which
is solved for all blocks of a chunk at once by recursive doubling (x_b += A^{2^l} x_{b−2^l},
l = 0, 1, …: log₂ of the block count passes, each one matrix product over all blocks);
only the chunk-to-chunk state is carried by a loop, over a handful of chunks per run. The
result is the sequential recurrence's, reassociated: it differs by rounding only (tested
against the sequential scan to 1e-12), and it is differentiable like any JAX function
(reverse mode runs the transposed products).

Why: a `lax.scan` over the ~10⁵ fine steps of a run costs a loop iteration of small
matrix-vector products per step (~150 ns on XLA:CPU, measured, ~50× the FLOP time of the
product); the blocked form does a few times the arithmetic in large matrix products.
"""

from __future__ import annotations

import functools

import equinox as eqx
import jax
import jax.numpy as jnp

from ._custom_types import Array


class ChunkPlan(eqx.Module):
    """Static shape of the blocked pass: `macro` macro steps (of `substeps` fine steps) per
    chunk, split into `blocks` blocks of `block` fine steps (macro·substeps = blocks·block),
    and `chunks` chunks, the first `pad` macro steps of the first chunk being padding."""

    macro: int = eqx.field(static=True)
    substeps: int = eqx.field(static=True)
    block: int = eqx.field(static=True)
    blocks: int = eqx.field(static=True)
    chunks: int = eqx.field(static=True)
    pad: int = eqx.field(static=True)


#: fine steps per chunk aimed at: large enough that the vectorised work of a chunk dwarfs
#: its loop iteration, small enough that a batch's intermediates stay moderate
#: (~40 doubles per fine step and member)
CHUNK_TARGET = 2048


def _block_cost(N, ny, block, blocks):
    """Modelled flops per fine step of `blocked_chunk` (see `flops_per_step`)."""
    levels = max(1, (blocks).bit_length())
    return 2 * N * ny * block + 2 * N * N + 2 * ny * N + 2 * N * N * levels / block


def chunk_plan(
    num_macro: int, substeps: int, num_states: int, num_outputs: int, target: int = CHUNK_TARGET
) -> ChunkPlan:
    """Macro steps per chunk (about `target` fine steps, as few padded macro steps as
    possible) and the block length of least modelled cost (2·N·n_y·B for the block outputs
    against 2N²·log₂(blocks)/B for the doubling passes; B ≤ 16 dividing the chunk)."""
    N, ny = max(num_states, 1), num_outputs
    chunks = max(1, -(-num_macro * substeps // target))
    macro = -(-num_macro // chunks)
    chunks = -(-num_macro // macro)
    fine = macro * substeps
    options = [b for b in range(1, min(fine, 16) + 1) if fine % b == 0]
    block = min(options, key=lambda b: _block_cost(N, ny, b, fine // b))
    return ChunkPlan(macro, substeps, block, fine // block, chunks, chunks * macro - num_macro)


class BlockedMaps(eqx.Module):
    """The matrices of the blocked recurrence for one (Φ, C) and `ChunkPlan` (built once per
    simulation; the rows of a block's stacked inputs are ordered (state, step)):

    - `Tc` (N·B, B·n_y): block inputs → block outputs C Z_{j+1} (zero start state);
    - `Te` (N·B, N): block inputs → block end state;
    - `Tz` (N·B, B·N): block inputs → block states (only for the history);
    - `Pc` (N, B·n_y), `Pz` (N, B·N): start state S → C Φ^{j+1} S, Φ^{j+1} S;
    - `doubling` (levels, N, N): A^{2^l}, A = Φ^B, for the block-start recursion.
    """

    Tc: Array
    Te: Array
    Tz: Array | None
    Pc: Array
    Pz: Array | None
    doubling: Array


def _powers(Phi, count):
    """[Φ⁰, Φ¹, …, Φ^{count−1}] stacked (count, N, N), by repeated multiplication."""
    N = Phi.shape[0]

    def step(P, _):
        return Phi @ P, P

    _, Ps = jax.lax.scan(step, jnp.eye(N, dtype=Phi.dtype), None, length=count)
    return Ps


def _toeplitz(Ps, size):
    """(n, i; j, m) ↦ Ps[j − i][m, n] for j ≥ i, else 0, flattened to (N·size, size·M):
    the lower-triangular block Toeplitz map of a block (Ps: (≥ size, M, N))."""
    M, N = Ps.shape[1], Ps.shape[2]
    idx = jnp.arange(size)
    lag = idx[None, :] - idx[:, None]  # (i, j)
    blocks = jnp.where((lag >= 0)[:, :, None, None], Ps[jnp.clip(lag, 0, size - 1)], 0.0)
    return jnp.transpose(blocks, (3, 0, 1, 2)).reshape(N * size, size * M)


def blocked_maps(Phi, C, plan: ChunkPlan, *, with_states: bool = False) -> BlockedMaps:
    """The `BlockedMaps` of Φ (N, N) and the output map C (n_y, N) for `plan`."""
    B = plan.block
    N = Phi.shape[0]
    ny = C.shape[0]
    Ps = _powers(Phi, B + 1)  # Φ⁰..Φ^B
    CPs = jnp.einsum("km,smn->skn", C, Ps)  # C Φ^s
    Tc = _toeplitz(CPs, B)  # C Z_{j+1} = Σ_{i ≤ j} C Φ^{j−i} g_i
    Te = jnp.transpose(Ps[B - 1 - jnp.arange(B)], (2, 0, 1)).reshape(N * B, N)  # Φ^{B−1−i}
    Pc = jnp.transpose(CPs[1:], (2, 0, 1)).reshape(N, B * ny)
    levels = max(1, plan.blocks.bit_length())
    pows = [Ps[B]]
    for _ in range(levels - 1):
        pows.append(pows[-1] @ pows[-1])
    Tz = Pz = None
    if with_states:
        Tz = _toeplitz(Ps, B)
        Pz = jnp.transpose(Ps[1:], (2, 0, 1)).reshape(N, B * N)
    return BlockedMaps(Tc, Te, Tz, Pc, Pz, jnp.stack(pows))


def blocked_chunk(maps: BlockedMaps, plan: ChunkPlan, Z0, G):
    """One chunk of the recurrence: `G` (N, L) the inputs g_j (points last, L = B·blocks)
    from the chunk start state `Z0` (N,). **Returns** (Y (n_y, L) = [C Z_1 … C Z_L], Z_L,
    and the states (N, L) = [Z_1 … Z_L] when `maps` holds their maps, else None)."""
    B, nb = plan.block, plan.blocks
    N = G.shape[0]
    g = jnp.transpose(G.reshape(N, nb, B), (1, 0, 2)).reshape(nb, N * B)  # (block; n, i)
    # block-start states: x_0 = Z0, x_{b+1} = A x_b + E_b, by recursive doubling
    x = jnp.concatenate([Z0[None], g @ maps.Te], 0)  # (nb + 1, N)
    for level in range(maps.doubling.shape[0]):
        shift = 1 << level
        if shift > nb:
            break
        moved = x[:-shift] @ maps.doubling[level].T
        x = x + jnp.concatenate([jnp.zeros((shift, N), x.dtype), moved], 0)
    S = x[:-1]
    ny = maps.Pc.shape[1] // B
    Y = g @ maps.Tc + S @ maps.Pc  # (nb, B·n_y), columns (j, k)
    Y = jnp.transpose(Y.reshape(nb, B, ny), (2, 0, 1)).reshape(ny, nb * B)
    Zs = None
    if maps.Tz is not None:
        Zs = g @ maps.Tz + S @ maps.Pz
        Zs = jnp.transpose(Zs.reshape(nb, B, N), (2, 0, 1)).reshape(N, nb * B)
    return Y, x[-1], Zs


def flops_per_step(plan: ChunkPlan, num_states: int, num_outputs: int) -> float:
    """Arithmetic of `blocked_chunk` per fine step (multiply-adds counted as 2)."""
    return _block_cost(num_states, num_outputs, plan.block, plan.blocks)


def chunk_recurrence(maps: BlockedMaps, plan: ChunkPlan, Phi, C, Z0, G):
    """`blocked_chunk` for one simulation; under `vmap` (batches, Monte Carlo) the
    step-by-step recurrence with the members vectorised, whose loop iteration is shared by
    all members (measured with 128 members of the 10-s case: 4× cheaper per member than
    the blocked form, whose small products become per-member batched products). Both give
    the same result up to rounding; derivatives (any mode, also under `vmap`) are those of
    `blocked_chunk`. **Returns** (Y (n_y, L), Z_L, states (N, L) or None)."""
    with_states = maps.Tz is not None
    return _chunk_recurrence(plan, with_states)(maps, Phi, C, Z0, G)


@functools.cache
def _chunk_recurrence(plan: ChunkPlan, with_states: bool):
    def plain(maps, Phi, C, Z0, G):
        return blocked_chunk(maps, plan, Z0, G)

    @jax.custom_batching.custom_vmap
    def batched(maps, Phi, C, Z0, G):
        return plain(maps, Phi, C, Z0, G)

    @batched.def_vmap
    def _rule(axis_size, in_batched, maps, Phi, C, Z0, G):
        _, b_phi, b_c, b_z, b_g = in_batched
        full = lambda x, b: x if b else jnp.broadcast_to(x, (axis_size,) + x.shape)  # noqa: E731
        Phi, C, Z0, G = full(Phi, b_phi), full(C, b_c), full(Z0, b_z), full(G, b_g)

        def step(z, g):  # z (members, N), g (members, N)
            z = jnp.einsum("bmn,bn->bm", Phi, z) + g
            y = jnp.einsum("bkn,bn->bk", C, z)
            return z, ((y, z) if with_states else y)

        ZL, ys = jax.lax.scan(step, Z0, jnp.moveaxis(G, 2, 0))
        if with_states:
            Y, Zs = jnp.moveaxis(ys[0], 0, 2), jnp.moveaxis(ys[1], 0, 2)
            return (Y, ZL, Zs), (True, True, True)
        return (jnp.moveaxis(ys, 0, 2), ZL, None), (True, True, None)

    @jax.custom_jvp
    def rec(maps, Phi, C, Z0, G):
        return batched(maps, Phi, C, Z0, G)

    @rec.defjvp
    def _jvp(primals, tangents):
        return jax.jvp(plain, primals, tangents)

    return rec
