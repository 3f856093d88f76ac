"""The srp command line: typer app, natural-language front end, shell."""
