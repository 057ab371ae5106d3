"""The command line: one module per command, composed in main.py. Each command calls one
library function and renders what it returns."""
