"""Semi-active damper controllers for hoist-mj."""
