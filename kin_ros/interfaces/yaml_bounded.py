"""YAML from a command line, parsed within budgets: ``load_yaml_bounded``.

``topic pub``, ``service call``, ``param set`` and ``param load`` take YAML from the user; a
document too large, nested too deeply or with too many values once its aliases are expanded (a
"billion laughs") is a one-line ``YamlError`` before anything is built from it.
"""

from __future__ import annotations

from typing import Any

import yaml

__all__ = ['YAML_MAX_BYTES', 'YAML_MAX_DEPTH', 'YAML_MAX_VALUES', 'YamlError',
           'load_yaml_bounded']

#: Budgets of YAML from a command line (``topic pub``, ``param set``, ``param load``,
#: ``service call``): its size, its nesting and its number of values once aliases are expanded.
YAML_MAX_BYTES = 4 << 20
YAML_MAX_DEPTH = 64
YAML_MAX_VALUES = 1_000_000


class YamlError(ValueError):
    """YAML that does not parse or exceeds a budget; ``where`` is `` at column N`` or ''."""

    def __init__(self, problem: str, where: str = ''):
        super().__init__(f'{problem}{where}')
        self.problem, self.where = problem, where


class _BoundedLoader(yaml.SafeLoader):
    """PyYAML's safe loader that refuses nesting deeper than ``YAML_MAX_DEPTH``."""

    def __init__(self, stream: str):
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        self._depth += 1
        try:
            if self._depth > YAML_MAX_DEPTH:
                mark = self.peek_event().start_mark
                raise YamlError(f'nested deeper than {YAML_MAX_DEPTH} levels',
                                f' at column {mark.column + 1}')
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def _expanded_size(root: Any) -> int:
    """Return the number of values of a composed YAML document, aliases expanded."""
    sizes: dict[int, int] = {}

    def size(node: Any) -> int:
        known = sizes.get(id(node))
        if known is not None:
            return known
        if isinstance(node, yaml.MappingNode):
            n = 1 + sum(size(k) + size(v) for k, v in node.value)
        elif isinstance(node, yaml.SequenceNode):
            n = 1 + sum(size(v) for v in node.value)
        else:
            n = 1
        sizes[id(node)] = n
        return n
    return size(root)


def load_yaml_bounded(text: str) -> Any:
    """``yaml.safe_load(text)`` within the budgets above; ``YamlError`` in one line otherwise.

    A document over ``YAML_MAX_BYTES``, nested deeper than ``YAML_MAX_DEPTH`` or with more than
    ``YAML_MAX_VALUES`` values after alias expansion (a "billion laughs") is refused before
    anything is built from it.
    """
    if len(text) > YAML_MAX_BYTES:
        raise YamlError(f'{len(text)} bytes is more than the {YAML_MAX_BYTES} bytes allowed')
    loader = _BoundedLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        n = _expanded_size(node)
        if n > YAML_MAX_VALUES:
            raise YamlError(f'{n} values once its aliases are expanded: more than the '
                            f'{YAML_MAX_VALUES} allowed')
        return loader.construct_document(node)
    except yaml.YAMLError as err:
        mark = getattr(err, 'problem_mark', None)
        where = f' at column {mark.column + 1}' if mark is not None else ''
        problem = getattr(err, 'problem', None) or str(err).splitlines()[0]
        raise YamlError(problem, where) from None
    except RecursionError:
        raise YamlError('nested too deeply') from None
    finally:
        loader.dispose()
