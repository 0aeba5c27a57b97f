"""Thin adapters that plug the AKKF filter and pipeline hooks into tracking libraries."""
