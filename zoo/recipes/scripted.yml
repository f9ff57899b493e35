description: "scripted controller (hand-written rules, no training)"
kind: controller
