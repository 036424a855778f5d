from fabricctl.cli import app

app(prog_name="fabricctl")
