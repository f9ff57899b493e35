description: "random heading rates (no training)"
kind: controller
