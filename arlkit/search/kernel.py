"""The compiled Monte-Carlo tree search over flat arrays (BAMCP / BAMCP++).

One call runs up to ``n_sims`` simulations. Each simulation follows one model from the
root posterior (root sampling), touched lazily (lazy sampling) and in fact never drawn:
with conjugate beliefs the reward means and transition rows are marginalised out, each
draw coming from the posterior predictive given the simulation's own earlier draws (a
Polya urn; same joint law, see :func:`_sim_step`). A simulation descends the
tree by UCB over ``(i, a)`` while the expansion part says a node is ready, creates at most
one node, runs a rollout from the first node that is not ready, and backs the return up.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from arlkit.search.parts import kernel_jit

# Helpers of the simulation loop are inlined into it (numba IR inlining): a call that passes
# the belief tuple would otherwise copy a dozen array structs per simulated step.
_inline_jit = nb.njit(cache=True, nogil=True, _nrt=False, inline="always")

__all__ = ["run_simulations", "new_root", "seed_rng", "extract_subtree"]


@kernel_jit
def seed_rng(seed):
    """Seed the RNG the kernels draw from (numba's, or NumPy's with the JIT disabled)."""
    np.random.seed(seed)


@kernel_jit
def _new_node(tree, state, depth, parent, edge, reward_bit):
    n = tree.num_nodes[0]
    tree.node_state[n] = state
    tree.node_depth[n] = depth
    tree.node_visits[n] = 0
    tree.node_value[n] = 0.0
    tree.node_parent[n] = parent
    tree.node_edge[n] = edge
    tree.node_reward[n] = reward_bit
    tree.node_sibling[n] = -1
    A = tree.edge_visits.shape[2]
    for i in range(2):
        for a in range(A):
            tree.edge_visits[n, i, a] = 0
            tree.edge_q[n, i, a] = 0.0
            tree.edge_child[n, i, a] = -1
    tree.num_nodes[0] = n + 1
    return n


@kernel_jit
def new_root(tree, state):
    """Reset ``tree`` to a single root node in ``state``."""
    tree.num_nodes[0] = 0
    _new_node(tree, state, 0, -1, -1, -1)


@_inline_jit
def _categorical(row, S):
    x = np.random.random()
    acc = 0.0
    for j in range(S - 1):
        acc += row[j]
        if x < acc:
            return j
    return S - 1


@_inline_jit
def _sim_step(s, a, t, sim_id, belief, model, start_state, episode_length, observed):
    """One step of the simulation's lazily sampled model: ``(reward, next_state, episode_end)``.

    An ``observed`` reward is drawn (the tree branches on it, and a learner may use it); an
    unobserved one is replaced by its mean under the sampled model. Nothing downstream
    depends on an unobserved draw, so the expected return is unchanged and the Bernoulli
    noise leaves the Q estimates (Rao-Blackwellisation); it also saves a random number.
    """
    r_alpha, r_beta, r_known, r_known_mean, r_scale, t_counts, t_known, t_probs, t_total = belief
    r_hits, r_draws, stamp_r, sim_counts, stamp_t, sim_total = model
    # Rewards are marginalised too: the Beta-Bernoulli predictive given the posterior and this
    # simulation's own observed draws of (s, a). An observed reward is drawn from it (the
    # tree branches on it); an unobserved one is replaced by the predictive mean, its
    # expectation given everything the simulation has seen. Nothing downstream depends on an
    # unobserved draw, so every Q keeps its expectation while the noise of rewards nobody
    # observes (and of their unknown means) leaves the estimates (Rao-Blackwellisation).
    if r_known[s, a]:
        p = r_known_mean[s, a]
    else:
        if stamp_r[s, a] != sim_id:
            r_hits[s, a] = 0.0
            r_draws[s, a] = 0.0
            stamp_r[s, a] = sim_id
        p = (r_alpha[s, a] + r_hits[s, a]) / (r_alpha[s, a] + r_beta[s, a] + r_draws[s, a])
    if observed:
        reward = 0.0
        hit = np.random.random() < p
        if hit:
            reward = r_scale[s, a]
        if not r_known[s, a]:
            r_draws[s, a] += 1.0
            if hit:
                r_hits[s, a] += 1.0
    else:
        reward = p * r_scale[s, a]
    if (t + 1) % episode_length == 0:
        return reward, start_state, True
    S = t_counts.shape[2]
    if t_known[s, a]:
        return reward, _categorical(t_probs[s, a], S), False
    # The row is never drawn either: a Polya urn over the posterior counts plus this simulation's
    # own draws from (s, a) gives the same joint distribution of next states as drawing
    # the row from its Dirichlet once and then sampling from it (exchangeability), with no
    # gamma draws (S of them per row, about 50 ns each, were two thirds of the time).
    if stamp_t[s, a] != sim_id:
        for j in range(S):
            sim_counts[s, a, j] = 0.0
        sim_total[s, a] = 0.0
        stamp_t[s, a] = sim_id
    x = np.random.random() * (t_total[s, a] + sim_total[s, a])
    acc = 0.0
    nxt = S - 1
    for j in range(S):
        acc += t_counts[s, a, j] + sim_counts[s, a, j]
        if x < acc:
            nxt = j
            break
    sim_counts[s, a, nxt] += 1.0
    sim_total[s, a] += 1.0
    return reward, nxt, False


@_inline_jit
def _select(tree, node, num_actions_s, i_lo, u):
    """UCB over (i, a): untried pairs first (uniformly among them), then the UCB argmax."""
    untried = 0
    for i in range(i_lo, 2):
        for a in range(num_actions_s):
            if tree.edge_visits[node, i, a] == 0:
                untried += 1
    if untried > 0:
        k = int(np.random.random() * untried)
        for i in range(i_lo, 2):
            for a in range(num_actions_s):
                if tree.edge_visits[node, i, a] == 0:
                    if k == 0:
                        return i, a
                    k -= 1
    log_n = math.log(tree.node_visits[node])
    best = -np.inf
    bi, ba = i_lo, 0
    for i in range(i_lo, 2):
        for a in range(num_actions_s):
            n = tree.edge_visits[node, i, a]
            v = tree.edge_q[node, i, a] + u * math.sqrt(log_n / n)
            if v > best:
                best = v
                bi, ba = i, a
    return bi, ba


@_inline_jit
def _find_child(tree, node, i, a, state, reward_bit):
    c = tree.edge_child[node, i, a]
    while c >= 0:
        if tree.node_state[c] == state and tree.node_reward[c] == reward_bit:
            return c
        c = tree.node_sibling[c]
    return -1


@kernel_jit
def run_simulations(tree, n_sims, first_sim_id, root_t, horizon, max_depth, u, u_by_depth, discount, cost, regular_rl,
                    num_actions, start_state, episode_length, belief, model, path_node, path_edge, path_net,
                    expansion_params, rollout_params, ws, qm, ready, begin, choose, learn):
    """Run up to ``n_sims`` simulations from the root (node 0).

    ``ready``/``begin``/``choose``/``learn`` are the parts' kernels (see
    :mod:`arlkit.search.parts`); :mod:`arlkit.search.composed` compiles a copy of this
    function with them bound as globals, which numba can cache on disk.

    Returns ``(simulations_done, transitions_simulated)``; fewer simulations than asked
    means the tree is full (the caller grows it and calls again).

    Shapes: ``num_actions [S]``; ``belief`` = (reward alpha, beta, known, known_mean,
    scale ``[S, A]``; transition counts ``[S, A, S]``, known ``[S, A]``, known probs
    ``[S, A, S]``, count totals ``[S, A]``); ``model`` = the simulation's own draws:
    observed successes and draws per reward ``[S, A]`` with their stamps ``[S, A]``,
    next-state counts ``[S, A, S]`` with their stamps ``[S, A]`` and totals ``[S, A]``;
    ``path_*`` ``[max_depth + 1]``.
    """
    capacity = tree.node_state.shape[0]
    A = tree.edge_visits.shape[2]
    i_lo = 1 if regular_rl else 0
    steps_total = 0
    for k in range(n_sims):
        if tree.num_nodes[0] + 1 > capacity:
            return k, steps_total
        sim_id = first_sim_id + k
        begin(ws, qm, rollout_params)
        node = 0
        s = tree.node_state[0]
        t = root_t
        depth = 0
        leaf_return = 0.0
        while True:
            if t >= horizon or depth >= max_depth:
                break
            if not ready(tree.node_visits[node], expansion_params):
                # Rollout from this node with non-query actions.
                g = 0.0
                disc = 1.0
                rs = s
                rt = t
                rd = depth
                while rt < horizon and rd < max_depth:
                    ra = choose(ws, rollout_params, rs, num_actions[rs])
                    r, s2, ep_end = _sim_step(rs, ra, rt, sim_id, belief, model, start_state, episode_length,
                                              regular_rl)
                    if regular_rl:  # a rollout never queries, so only in plain RL does it see rewards
                        learn(ws, rollout_params, rs, ra, r, s2, ep_end, num_actions[s2])
                    g += disc * r
                    disc *= discount
                    rs = s2
                    rt += 1
                    rd += 1
                    steps_total += 1
                leaf_return = g
                break
            # UCB's constant should match the range of the returns it compares, which shrinks
            # with the steps left: u_by_depth scales it by the share of the search depth left.
            u_here = u * (max_depth - depth) / max_depth if u_by_depth else u
            i, a = _select(tree, node, num_actions[s], i_lo, u_here)
            r, s2, ep_end = _sim_step(s, a, t, sim_id, belief, model, start_state, episode_length,
                                      i == 1)
            steps_total += 1
            net = r
            reward_bit = -1
            if i == 1:
                reward_bit = 1 if r > 0.0 else 0
                net = r - cost
                learn(ws, rollout_params, s, a, r, s2, ep_end, num_actions[s2])
            path_node[depth] = node
            path_edge[depth] = i * A + a
            path_net[depth] = net
            child = _find_child(tree, node, i, a, s2, reward_bit)
            if child < 0:
                child = _new_node(tree, s2, depth + 1, node, i * A + a, reward_bit)
                tree.node_sibling[child] = tree.edge_child[node, i, a]
                tree.edge_child[node, i, a] = child
            node = child
            s = s2
            t += 1
            depth += 1
        # Backup: the leaf's value, then every edge on the path, bottom up.
        g = leaf_return
        tree.node_visits[node] += 1
        tree.node_value[node] += (g - tree.node_value[node]) / tree.node_visits[node]
        for d in range(depth - 1, -1, -1):
            g = path_net[d] + discount * g
            p = path_node[d]
            i = path_edge[d] // A
            a = path_edge[d] % A
            tree.edge_visits[p, i, a] += 1
            tree.edge_q[p, i, a] += (g - tree.edge_q[p, i, a]) / tree.edge_visits[p, i, a]
            tree.node_visits[p] += 1
            tree.node_value[p] += (g - tree.node_value[p]) / tree.node_visits[p]
    return n_sims, steps_total


@nb.njit(cache=True, nogil=True)
def extract_subtree(src, root, dst):
    """Copy the subtree of ``src`` below node ``root`` into ``dst`` (renumbered breadth-first,
    ``root`` becoming node 0, depths relative to it). ``dst`` needs capacity for the subtree;
    returns its node count. Used for tree reuse between real steps."""
    n_src = src.num_nodes[0]
    A = src.edge_visits.shape[2]
    new_id = np.full(n_src, -1, dtype=np.int64)
    order = np.empty(n_src, dtype=np.int64)
    order[0] = root
    new_id[root] = 0
    head = 0
    tail = 1
    while head < tail:
        v = order[head]
        head += 1
        for i in range(2):
            for a in range(A):
                c = src.edge_child[v, i, a]
                while c >= 0:
                    new_id[c] = tail
                    order[tail] = c
                    tail += 1
                    c = src.node_sibling[c]
    base_depth = src.node_depth[root]
    for k in range(tail):
        v = order[k]
        dst.node_state[k] = src.node_state[v]
        dst.node_depth[k] = src.node_depth[v] - base_depth
        dst.node_visits[k] = src.node_visits[v]
        dst.node_value[k] = src.node_value[v]
        if k == 0:
            dst.node_parent[k] = -1
            dst.node_edge[k] = -1
            dst.node_reward[k] = -1
            dst.node_sibling[k] = -1
        else:
            dst.node_parent[k] = new_id[src.node_parent[v]]
            dst.node_edge[k] = src.node_edge[v]
            dst.node_reward[k] = src.node_reward[v]
            sib = src.node_sibling[v]
            dst.node_sibling[k] = new_id[sib] if sib >= 0 else -1
        for i in range(2):
            for a in range(A):
                dst.edge_visits[k, i, a] = src.edge_visits[v, i, a]
                dst.edge_q[k, i, a] = src.edge_q[v, i, a]
                c = src.edge_child[v, i, a]
                dst.edge_child[k, i, a] = new_id[c] if c >= 0 else -1
    dst.num_nodes[0] = tail
    return tail
