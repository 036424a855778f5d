# Broken on purpose: nothing but this comment.
