# yaml-language-server: $schema=../schemas/layer.schema.json
# Planner-guided way-points (issue 24; off by default: `generic_planned.yaml` adds this layer): a collision-free
# joint path from the start to an IK goal configuration (RRT-Connect, fabricctl/planner.py), followed as a moving
# attractor. Constants chosen a priori (no split): a 3 cm clearance (twice the barriers' 1.5 cm margin),
# 0.3 rad look-ahead; chosen on the public worlds' tuning part (dresser_task_oriented_0000): the gain k = 60 and
# metric 5 (k = 10, metric 1 let the objective pull the arm off the path into the stall the layer is for).
name: planner
terms:
  - name: path
    type: planned_path
    params: {lambda_p: 5.0, k: 60.0, alpha_psi: 10.0, lookahead: 0.3, release: 0.3, clearance: 0.03, joint_margin: 0.05}
