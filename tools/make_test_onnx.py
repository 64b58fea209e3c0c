#!/usr/bin/python3
"""Writes the tiny ONNX networks of test/data/onnx/ (run from the repository root with the system
python, /usr/bin/python3 tools/make_test_onnx.py, after apt-get install python3-onnx):

  tiny_xfeat.onnx       input "image" 1x1x16x16 -> feats 1x64x2x2, keypoints 1x65x2x2, heatmap 1x1x2x2
  tiny_superpoint.onnx  input "image" 1x1x16x16 -> semi 1x65x2x2, desc 1x256x2x2

The same output signatures as XFeat and SuperPoint, with hand-set weights (no trained weights):
each is an 8x8 stride-8 convolution of the input, so every output is a hand-computable function
of the image (see test/descriptor_extractor_test.cc):
  score channel k = r*8+c (k < 64): 10 x pixel (r, c) of the cell; channel 64 (dustbin): 0;
  descriptor channel 0: mean of the cell; 1: constant 1 (bias); 2: pixel (2, 5) of the cell; others 0;
  heatmap (XFeat's reliability): constant 0.5 (bias).
"""
import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

GAIN = 10.0


def conv(name, out, weight, bias):
    return (helper.make_node("Conv", ["image", name + "_w", name + "_b"], [out], kernel_shape=[8, 8], strides=[8, 8]),
            [numpy_helper.from_array(weight.astype(np.float32), name + "_w"), numpy_helper.from_array(bias.astype(np.float32), name + "_b")])


def score_weights():
    w = np.zeros((65, 1, 8, 8))
    for k in range(64):
        w[k, 0, k // 8, k % 8] = GAIN
    return w, np.zeros(65)


def descriptor_weights(dim):
    w = np.zeros((dim, 1, 8, 8))
    b = np.zeros(dim)
    w[0, 0, :, :] = 1.0 / 64.0
    b[1] = 1.0
    w[2, 0, 2, 5] = 1.0
    return w, b


def model(outputs, name):
    nodes, inits, infos = [], [], []
    for out, (w, b) in outputs:
        n, i = conv(out, out, w, b)
        nodes.append(n)
        inits += i
        infos.append(helper.make_tensor_value_info(out, TensorProto.FLOAT, [1, w.shape[0], 2, 2]))
    graph = helper.make_graph(nodes, name, [helper.make_tensor_value_info("image", TensorProto.FLOAT, [1, 1, 16, 16])], infos, inits)
    m = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 11)], producer_name="loopdetect tools/make_test_onnx.py")
    m.ir_version = 7
    onnx.checker.check_model(m)
    return m


onnx.save(model([("feats", descriptor_weights(64)), ("keypoints", score_weights()), ("heatmap", (np.zeros((1, 1, 8, 8)), np.array([0.5])))],
                "tiny_xfeat"), "test/data/onnx/tiny_xfeat.onnx")
onnx.save(model([("semi", score_weights()), ("desc", descriptor_weights(256))], "tiny_superpoint"), "test/data/onnx/tiny_superpoint.onnx")
