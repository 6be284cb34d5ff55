"""Experiment runner: paper scenarios, metrics, figures and report (imports core and sim, never rclpy)."""
