"""Calibra: dataset observability and coreset selection for robot imitation learning."""

__version__ = "0.1.0"


def open(source, **options):  # noqa: A001 - the public name the design asks for
    """Land (or reuse) a dataset and return a handle on its catalog.

    Args:
        source: a local dataset folder or a Hugging Face Hub ID (``lerobot/pusht``).
        **options: ``workspace``, ``action_key``, ``state_key``, ``on_step``, ``gripper_dims``,
            ``sigma_limit``, ``source_options`` (see :func:`calibra.dataset.open_dataset`).

    Returns:
        A :class:`calibra.dataset.Dataset`.
    """
    from calibra.dataset import open_dataset

    return open_dataset(source, **options)
