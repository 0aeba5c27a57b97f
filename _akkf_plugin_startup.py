"""Start-up hook of akkf-plugin, run from ``akkf_plugin_startup.pth`` at interpreter start.

It only installs a tiny import hook (no torch, no Ultralytics, no numpy are imported here): when a tracking library
module listed in :data:`TARGETS` is imported later, the hook runs the matching ``akkf_plugin.registry`` function
right after that module has executed, so ``tracker=akkf.yaml`` works without ``import akkf_plugin``.

Switch it off with the environment variable ``AKKF_PLUGIN_AUTOLOAD=0``. ``import akkf_plugin`` always registers.
"""

import os
import sys

# module imported by the user -> function in akkf_plugin.registry called with the executed module
TARGETS = {
    "ultralytics.trackers.track": "register_ultralytics",
    "boxmot.trackers.registry": "register_boxmot",  # the tracker tables (create_tracker, click --tracker choices)
    "boxmot.engine.cli": "register_boxmot",  # the root `boxmot --help` text, built before the registry is imported
}
DISABLE_VALUES = ("0", "false", "no", "off")


def _run(module_name, module, strict):
    """Call the registration for ``module_name``; a failure is an error if ``strict``, else a clear warning."""
    try:
        from akkf_plugin import registry

        getattr(registry, TARGETS[module_name])(module)
    except Exception as e:  # reported, not hidden: the host library stays usable without the plugin
        if strict:
            raise
        import warnings

        warnings.warn(
            f"akkf_plugin could not register its trackers with {module_name}: {type(e).__name__}: {e}. "
            "Set AKKF_PLUGIN_AUTOLOAD=0 to skip this start-up hook.",
            RuntimeWarning,
            stacklevel=2,
        )


class _Loader:
    """Wraps a module loader: executes the module, then registers the plugin with it."""

    def __init__(self, loader, name):
        self._loader, self._name = loader, name

    def create_module(self, spec):
        return self._loader.create_module(spec)

    def exec_module(self, module):
        self._loader.exec_module(module)
        _run(self._name, module, strict=False)

    def __getattr__(self, attr):  # get_data, is_package, get_resource_reader, ... go to the real loader
        return getattr(self._loader, attr)


class _Finder:
    """``sys.meta_path`` entry that only reacts to the modules in :data:`TARGETS`."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname not in TARGETS:
            return None
        for finder in sys.meta_path:
            if finder is self or not hasattr(finder, "find_spec"):
                continue
            spec = finder.find_spec(fullname, path, target)
            if spec is not None:
                if spec.loader is not None and hasattr(spec.loader, "exec_module"):
                    spec.loader = _Loader(spec.loader, fullname)
                return spec
        return None


def install(strict=False):
    """Install the import hook once; register at once with target modules that are already imported."""
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.insert(0, _Finder())
    for name in TARGETS:
        module = sys.modules.get(name)
        if module is not None and getattr(module, "__spec__", None) is not None:
            _run(name, module, strict)


def enabled():
    """Whether the start-up hook is switched on (``AKKF_PLUGIN_AUTOLOAD`` unset or not a false value)."""
    return os.environ.get("AKKF_PLUGIN_AUTOLOAD", "1").strip().lower() not in DISABLE_VALUES


if __name__ != "__main__" and enabled() and "akkf_plugin" not in sys.modules:
    install()
