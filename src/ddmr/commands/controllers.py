"""`ddmr controllers`: the registered laws (plug-ins included), presets and aliases."""

from __future__ import annotations

import typer

__all__ = ["register", "controllers_command"]


def controllers_command() -> None:
    """List the outer and inner laws (built-in and plug-in), inner presets and aliases; a
    controller is named OUTER+INNER or by an alias."""
    from ddmr.config import registry

    def rows(title, laws):
        typer.echo(title)
        width = max(map(len, laws), default=0)
        for name, law in laws.items():
            where = "" if law.module.startswith("ddmr.") else f"  [plug-in: {law.module}]"
            typer.echo(f"  {name:<{width}}  {law.title}{where}")

    rows("outer laws:", registry.outer_laws())
    rows("inner laws:", registry.inner_laws())
    typer.echo("inner presets:")
    for name, (law, values) in registry.inner_presets().items():
        fixed = ", ".join(f"{k} = {v!r}" for k, v in values.items())
        typer.echo(f"  {name}  {law} with {fixed}")
    typer.echo("aliases:")
    for name, full in registry.ALIASES.items():
        typer.echo(f"  {name}  {full}")
    for message in registry.plugin_errors():
        typer.echo(f"warning: {message}", err=True)


def register(app: typer.Typer) -> None:
    """Add `controllers` to ``app``."""
    app.command("controllers")(controllers_command)
