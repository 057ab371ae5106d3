"""An adapter's per-file work, run here or as the engine's tasks, with the outcomes in file order.

``read`` takes a list of jobs (picklable tuples naming a file or a demo) and returns one outcome
per job; a module-level function, so a Ray worker imports it rather than receiving its code. The
driver writes the episodes from the outcomes in order, so the numbering and the landed files are
the same whether or not the reading ran on shards.
"""


def outcomes(jobs: list, read, mapper, on_step, label: str):
    """(job, outcome) for every job in order: read here one job at a time, or on the mapper's
    shards of jobs (the driver then holds one shard's outcomes at a time)."""
    shards = mapper.file_shards(jobs) if mapper is not None else [jobs]
    if len(shards) <= 1:  # one shard: no task is worth its start
        for i, job in enumerate(jobs):
            if on_step:
                on_step(f"landing {label(job)}", done=i, total=len(jobs))
            yield job, read([job])[0]
        return
    done = 0
    for shard, found in zip(shards, mapper.imap(read, shards), strict=True):
        done += len(shard)
        if on_step:
            on_step("landing on shards", done=done, total=len(jobs))
        yield from zip(shard, found, strict=True)
