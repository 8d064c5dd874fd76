
#: Modules other plugin packages may import (``tests/core/test_import_rules.py``): none,
#: grammars are reached by name through ``vbc_grammars``.
PUBLIC_MODULES: tuple[str, ...] = ()
