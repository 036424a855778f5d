# Broken on purpose: a tab in the indentation.
name: tab_indent
execution:
	law: damping
