"""``softarm.sweep``: one evaluation mapped over many items (robot descriptions, arms, pose
chunks), in this process or on a Dask cluster, with the results back in input order.

Everything softarm makes pickles (an ``Arm`` travels as its description's TOML text, results
as their arrays), so an evaluation can be shipped to any engine; this module is the small glue
for ``dask.distributed`` (``pip install softarm[dask]``), which is imported only when a client
or an address is given.
"""

from __future__ import annotations

from typing import Any, Callable, List, Optional, Sequence, TypeVar, Union

Item = TypeVar("Item")
Result = TypeVar("Result")

__all__ = ["sweep"]


def _evaluate_chunk(evaluate: Callable[[Any], Any], chunk: Sequence[Any]) -> List[Any]:
    """One task: the evaluation of a chunk of consecutive items."""
    return [evaluate(item) for item in chunk]


def sweep(
    items: Sequence[Item],
    evaluate: Callable[[Item], Result],
    client: Union[None, str, Any] = None,
    *,
    chunk: int = 1,
    on_result: Optional[Callable[[int, Result], None]] = None,
) -> List[Result]:
    """``[evaluate(item) for item in items]``, serially or on a Dask cluster.

    items: the inputs, e.g. robot descriptions (dicts of ``Arm.to_dict()``'s form), ``Arm``
        objects, or chunks of a pose batch (``np.array_split(tips, k)``). With a client each
        must pickle.
    evaluate: a function of one item. With a client it is sent to the workers with
        cloudpickle: lambdas, closures and functions of ``__main__`` travel by value, a
        function of another module needs that module importable on the workers (or
        ``cloudpickle.register_pickle_by_value(module)``).
    client: None (the default) runs in this process, in input order. A
        ``dask.distributed.Client`` runs on its cluster (a ``LocalCluster`` or a real one); a
        str is a scheduler address ("tcp://10.0.0.5:8786", "127.0.0.1:8786"), for which a
        Client is opened and closed again.
    chunk: consecutive items per task (≥ 1). A task costs the scheduler about a millisecond:
        make tasks of tens of milliseconds or more (several designs, or thousands of poses,
        per task).
    on_result: optional ``on_result(index, result)``, called for each item as its result
        arrives (in completion order on a cluster, input order serially): progress,
        checkpointing.

    Returns the results in input order, whatever order they were computed in. An exception
    raised by ``evaluate`` is raised again here (on a cluster the other tasks are cancelled).
    Each evaluation is computed as it would be alone, so a cluster run equals a serial run
    exactly. Raises ValueError for chunk < 1 and ImportError when a client is asked for and
    dask.distributed is not installed.
    """
    items = list(items)
    if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
        raise ValueError(f"chunk must be an integer ≥ 1, got {chunk!r}")
    if client is None:
        results = []
        for i, item in enumerate(items):
            result = evaluate(item)
            if on_result is not None:
                on_result(i, result)
            results.append(result)
        return results

    try:
        from distributed import Client, as_completed
    except ImportError as e:  # pragma: no cover - exercised only without dask installed
        raise ImportError(
            "softarm.sweep with a client needs dask.distributed: pip install softarm[dask]"
        ) from e

    own_client = isinstance(client, str)
    if own_client:
        client = Client(client)
    try:
        starts = list(range(0, len(items), chunk))
        futures = [
            client.submit(_evaluate_chunk, evaluate, items[s : s + chunk], pure=False)
            for s in starts
        ]
        start_of = {f.key: s for f, s in zip(futures, starts)}
        results: List[Any] = [None] * len(items)
        try:
            for future, values in as_completed(futures, with_results=True):
                s = start_of[future.key]
                for offset, value in enumerate(values):
                    results[s + offset] = value
                    if on_result is not None:
                        on_result(s + offset, value)
        except BaseException:
            client.cancel(futures)
            raise
        return results
    finally:
        if own_client:
            client.close()
