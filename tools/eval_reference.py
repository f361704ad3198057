#!/usr/bin/env python3
"""Independent reference for casg's eval/ library: writes the golden fixtures in tests/data/eval/.

Run from the repository root with a Python that has numpy, scipy and what librosa imports (numba,
soundfile, ...; on the dev machine that is Debian's /usr/bin/python3; the pyenv python3 on PATH has
no numpy):

    /usr/bin/python3 tools/eval_reference.py [--librosa-0.10.1 DIR] [--librosa-0.8.0 DIR]
                                             [--librosa-0.10.2 DIR]

Each DIR holds the `librosa/` package of that release (e.g. `git -C /work/.mirror/librosa+librosa/repo
archive 0.10.1 librosa | tar -x -C DIR`); a DIR not given is extracted from the librosa mirror. It
regenerates every file in tests/data/eval/ (see tests/data/eval/README.md) and prints a summary.

Which upstream code it follows, and how:
- PantoMatrix/PantoMatrix @ 6ca70b9541285b124da2eeedcd80f7c5a54eb111: the EMAGE_2024 and BEAT_2022
  `alignment` classes (utils/metric.py: load_audio, load_pose, GAHR, calculate_align) and BEAT_2022's
  `FIDCalculator.frechet_distance` (dataloaders/data_tools.py) are RUN VERBATIM: their source is
  embedded below (UPSTREAM_BLOCKS, each tagged with file and line range) and exec'd. When the git
  mirror is present, the embedded text is checked line by line against it before anything runs.
  The callers (EMAGE_2024/emage_trainer.py:771-777,815; BEAT_2022/test.py:152-153,206-214) are
  reproduced in emage_* / beat2022_* below with the same expressions.
- lisiyao21/Bailando @ cc90b98bff81c9709570db413c9610c2562e27ca: kinetic features
  (utils/features/kinetic.py, utils/features/utils.py, precedence bug included) and normalize /
  calc_fid / calculate_avg_distance (utils/metrics_new.py) are RUN VERBATIM the same way; only the
  frame time is injected (1/30 s, our motion's, instead of the hard-coded 1/60 default).
- librosa: the REAL librosa of the version each project pins, imported from its source tree
  (tools/librosa_source.py; it is not pip-installable here, tools/librosa_stubs/ stands in for
  soxr / resampy, which librosa imports but nothing here calls): 0.10.1 for EMAGE_2024
  (librosa/librosa tag 0.10.1, commit 09e4a622456bbad314e2e6d5c75879f56d728b9b) and 0.8.0 for
  BEAT_2022 (tag 0.8.0, commit f76aeee5d018fc36d3aa3e4d4e9ad7851755cefb). Each section runs in a
  fresh interpreter holding only its own librosa, and the upstream code calls that module itself,
  so every version quirk is the real one (0.8.0's fmax 11025, 'reflect' padding and in-place
  normalisation of the caller's envelope; 0.10.1's 'constant' padding and fmax sr/2; both take
  the float32 samples through a complex64 STFT, as in the upstream runs). The only thing added is
  a recorder (LibrosaTrace) that copies what onset_strength returned and what onset_detect handed
  to util.peak_pick, so the fixtures can expose them. When the librosa mirror is present each
  source tree is first compared file by file with its tag. The pinned versions' peak picks (scipy
  filters) are also checked against librosa 0.10.2.post1's per-frame loop (tag 0.10.2.post1,
  commit c295e2ada7c307bc55765b1fc72ef5c1cb7cbbac), the algorithm casg implements.
- Re-implemented here (no upstream code exists that runs without torch / SMPL-X): the BVH parser +
  forward kinematics, EMAGE's mmae statistic (EMAGE_2024/dataloaders/beat_sep_lower.py:181-195,
  mean central-difference speed), the "corrected" EMAGE beat mask, and the decision margins.

The definitions the fixtures follow are /work/shared/reference/METRICS.md plus the casg eval brief
(ZEGGS take in place of SMPL-X; see tests/data/eval/README.md for every assumption).
"""
import argparse
import collections
import concurrent.futures
import contextlib
import functools
import hashlib
import io
import json
import math
import multiprocessing
import pathlib
import subprocess
import sys
import tempfile
import types

import numpy as np
import scipy.io.wavfile
import scipy.linalg
from scipy.signal import argrelextrema

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import librosa_source  # noqa: E402  (imports no librosa: each version loads in its own process)

REPO = pathlib.Path(__file__).resolve().parent.parent
OUT = REPO / "tests" / "data" / "eval"
BVH_PATH = REPO / "data" / "zeggs" / "067_Speech_2_x_1_0.bvh"
WAV_PATH = REPO / "data" / "zeggs" / "067_Speech_2_x_1_0.wav"

EMAGE_LIBROSA, BEAT_LIBROSA = "0.10.1", "0.8.0"  # what EMAGE_2024 / BEAT_2022 pin
LOOP_LIBROSA = "0.10.2.post1"  # first release with the per-frame peak_pick loop casg implements
COMMITS = {
    "PantoMatrix": "6ca70b9541285b124da2eeedcd80f7c5a54eb111",
    "Bailando": "cc90b98bff81c9709570db413c9610c2562e27ca",
    "librosa_0.8.0": librosa_source.TAGS["0.8.0"],
    "librosa_0.10.1": librosa_source.TAGS["0.10.1"],
    "librosa_0.10.2.post1": librosa_source.TAGS["0.10.2.post1"],
}
MIRRORS = {  # optional: used only to check the embedded copies (librosa: see librosa_source.py)
    "PantoMatrix": pathlib.Path("/work/.mirror/PantoMatrix+PantoMatrix/repo"),
    "Bailando": pathlib.Path("/work/.mirror/lisiyao21+Bailando/repo"),
}

FPS = 30
AUDIO_SR = 16000
# EMAGE's upper_body (SMPL-X spine1-3, neck, collars, head, shoulders, elbows, wrists) mapped by
# name onto the ZEGGS skeleton, in the order the C++ uses.
UPPER_BODY = ["Spine", "Spine2", "Spine3", "Neck", "RightShoulder", "LeftShoulder", "Head",
              "RightArm", "LeftArm", "RightForeArm", "LeftForeArm", "RightHand", "LeftHand"]
EMAGE_ALIGN_MASK = 60          # PM:E/emage_trainer.py self.align_mask
BEAT_T_START, BEAT_T_END = 10, 500  # PM:B/test.py:152-153 (seconds)
BEAT_POSE_FPS = 15
BEAT_SLOT_FIRST_CHANNEL = 36   # row[30:39] concat ... -> vel[:, 6:9] = row[36:39] ("right_wrist")
DELAYS_S = ["0.5", "1", "1.5", "2", "3", "4"]
KINETIC_WINDOW, KINETIC_STRIDE, KINETIC_SHIFT = 120, 15, 60


# ==================================================================================================
# Upstream code, verbatim. Each block is the concatenation of the tagged line ranges of one file;
# "# [path:a-b]" lines are ours (they are comments, so the block still runs). Do not edit: the
# check in verify_upstream_blocks() compares every line (trailing whitespace aside) with the mirror.
# ==================================================================================================

UPSTREAM_BLOCKS = {
    # PantoMatrix, EMAGE_2024: the `alignment` class minus its plotting / unused helpers.
    "emage_alignment": ("PantoMatrix", r'''
# [scripts/EMAGE_2024/utils/metric.py:54-127]
class alignment(object):
    def __init__(self, sigma, order, mmae=None, upper_body=[3,6,9,12,13,14,15,16,17,18,19,20,21]):
        self.sigma = sigma
        self.order = order
        self.upper_body= upper_body
        # self.times = self.oenv = self.S = self.rms = None
        self.pose_data = []
        self.mmae = mmae
        self.threshold = 0.3
    
    def load_audio(self, wave, t_start=None, t_end=None, without_file=False, sr_audio=16000):
        hop_length = 512
        if without_file:
            y = wave
            sr = sr_audio
        else: y, sr = librosa.load(wave)
        if t_start is None:
            short_y = y
        else:
            short_y = y[t_start:t_end]
        # print(short_y.shape)
        onset_t = librosa.onset.onset_detect(y=short_y, sr=sr_audio, hop_length=hop_length, units='time')
        return onset_t

    def load_pose(self, pose, t_start, t_end, pose_fps, without_file=False):
        data_each_file = []
        if without_file:
            for line_data_np in pose: #,args.pre_frames, args.pose_length
                data_each_file.append(line_data_np)
                    #data_each_file.append(np.concatenate([line_data_np[9:18], line_data_np[75:84], ],0))
        else: 
            with open(pose, "r") as f:
                for i, line_data in enumerate(f.readlines()):
                    if i < 432: continue
                    line_data_np = np.fromstring(line_data, sep=" ",)
                    if pose_fps == 15:
                        if i % 2 == 0:
                            continue
                    data_each_file.append(np.concatenate([line_data_np[30:39], line_data_np[112:121], ],0))
                    
        data_each_file = np.array(data_each_file)
        #print(data_each_file.shape)
        
        joints = data_each_file.transpose(1, 0)
        dt = 1/pose_fps
        # first steps is forward diff (t+1 - t) / dt
        init_vel = (joints[:, 1:2] - joints[:, :1]) / dt
        # middle steps are second order (t+1 - t-1) / 2dt
        middle_vel = (joints[:, 2:] - joints[:, 0:-2]) / (2 * dt)
        # last step is backward diff (t - t-1) / dt
        final_vel = (joints[:, -1:] - joints[:, -2:-1]) / dt
        #print(joints.shape, init_vel.shape, middle_vel.shape, final_vel.shape)
        vel = np.concatenate([init_vel, middle_vel, final_vel], 1).transpose(1, 0).reshape(data_each_file.shape[0], -1, 3)
        #print(vel.shape)
        #vel = data_each_file.reshape(data_each_file.shape[0], -1, 3)[1:] - data_each_file.reshape(data_each_file.shape[0], -1, 3)[:-1]
        vel = np.linalg.norm(vel, axis=2) / self.mmae
        
        beat_vel_all = []
        for i in range(vel.shape[1]):
            vel_mask = np.where(vel[:, i]>self.threshold)
            #print(vel.shape)
            #t_end = 80
            #vel[::2, :] -= 0.000001
            #print(vel[t_start:t_end, i], vel[t_start:t_end, i].shape)
            beat_vel = argrelextrema(vel[t_start:t_end, i], np.less, order=self.order) # n*47
            #print(beat_vel, t_start, t_end)
            beat_vel_list = []
            for j in beat_vel[0]:
                if j in vel_mask[0]:
                    beat_vel_list.append(j)
            beat_vel = np.array(beat_vel_list)
            beat_vel_all.append(beat_vel)
        #print(beat_vel_all)
        return beat_vel_all #beat_right_arm, beat_right_shoulder, beat_right_wrist, beat_left_arm, beat_left_shoulder, beat_left_wrist
# [scripts/EMAGE_2024/utils/metric.py:199-242]
    @staticmethod
    def motion_frames2time(vel, offset, pose_fps):
        time_vel = vel/pose_fps + offset 
        return time_vel    
    
    @staticmethod
    def GAHR(a, b, sigma):
        dis_all_a2b = 0
        dis_all_b2a = 0
        for b_each in b:
            l2_min = np.inf
            for a_each in a:
                l2_dis = abs(a_each - b_each)
                if l2_dis < l2_min:
                    l2_min = l2_dis
            dis_all_b2a += math.exp(-(l2_min**2)/(2*sigma**2))
        dis_all_b2a /= len(b)
        return dis_all_b2a 
    
    @staticmethod
    def fix_directed_GAHR(a, b, sigma):
        a = alignment.motion_frames2time(a, 0, 30)
        b = alignment.motion_frames2time(b, 0, 30)
        t = len(a)/30
        a = [0] + a + [t]
        b = [0] + b + [t]
        dis_a2b = alignment.GAHR(a, b, sigma)
        return dis_a2b

    def calculate_align(self, onset_bt_rms, beat_vel, pose_fps=30):
        audio_bt = onset_bt_rms
        avg_dis_all_b2a_list = []
        for its, beat_vel_each in enumerate(beat_vel):
            if its not in self.upper_body:
                continue
            #print(beat_vel_each)
            #print(audio_bt.shape, beat_vel_each.shape)
            pose_bt = self.motion_frames2time(beat_vel_each, 0, pose_fps)
            #print(pose_bt)
            avg_dis_all_b2a_list.append(self.GAHR(pose_bt, audio_bt, self.sigma))
        # avg_dis_all_b2a = max(avg_dis_all_b2a_list)
        avg_dis_all_b2a = sum(avg_dis_all_b2a_list)/len(avg_dis_all_b2a_list) #max(avg_dis_all_b2a_list)
        #print(avg_dis_all_b2a, sum(avg_dis_all_b2a_list)/47)
        return avg_dis_all_b2a  
'''),
    # PantoMatrix, BEAT_2022: the `alignment` class minus its plotting / unused helpers.
    "beat_alignment": ("PantoMatrix", r'''
# [scripts/BEAT_2022/utils/metric.py:51-107]
class alignment(object):
    def __init__(self, sigma, order):
        self.sigma = sigma
        self.order = order
        self.times = self.oenv = self.S = self.rms = None
        self.pose_data = []
    
    def load_audio(self, wave, t_start, t_end, without_file=False, sr_audio=16000):
        if without_file:
            y = wave
            sr = sr_audio
        else: y, sr = librosa.load(wave)
        short_y = y[t_start*sr:t_end*sr]
        self.oenv = librosa.onset.onset_strength(y=short_y, sr=sr)
        self.times = librosa.times_like(self.oenv)
        # Detect events without backtracking
        onset_raw = librosa.onset.onset_detect(onset_envelope=self.oenv, backtrack=False)
        onset_bt = librosa.onset.onset_backtrack(onset_raw, self.oenv)
        self.S = np.abs(librosa.stft(y=short_y))
        self.rms = librosa.feature.rms(S=self.S)
        onset_bt_rms = librosa.onset.onset_backtrack(onset_raw, self.rms[0])
        return onset_raw, onset_bt, onset_bt_rms

    def load_pose(self, pose, t_start, t_end, pose_fps, without_file=False):
        data_each_file = []
        if without_file:
            for line_data_np in pose: #,args.pre_frames, args.pose_length
                data_each_file.append(np.concatenate([line_data_np[30:39], line_data_np[112:121], ],0))
        else: 
            with open(pose, "r") as f:
                for i, line_data in enumerate(f.readlines()):
                    if i < 432: continue
                    line_data_np = np.fromstring(line_data, sep=" ",)
                    if pose_fps == 15:
                        if i % 2 == 0:
                            continue
                    data_each_file.append(np.concatenate([line_data_np[30:39], line_data_np[112:121], ],0))
        data_each_file = np.array(data_each_file)
        vel= data_each_file[1:, :] - data_each_file[:-1, :]
        # l1 
        # vel_rigth_shoulder = abs(vel[:, 0]) + abs(vel[:, 1]) + abs(vel[:, 2])
        # vel_rigth_arm = abs(vel[:, 3]) + abs(vel[:, 4]) + abs(vel[:, 5])
        # vel_rigth_wrist = abs(vel[:, 6]) + abs(vel[:, 7]) + abs(vel[:, 8])
        # l2
        vel_right_shoulder = np.linalg.norm(np.array([vel[:, 0], vel[:, 1], vel[:, 2]]), axis=0)
        vel_right_arm = np.linalg.norm(np.array([vel[:, 3], vel[:, 4], vel[:, 5]]), axis=0)
        vel_right_wrist = np.linalg.norm(np.array([vel[:, 6], vel[:, 7], vel[:, 8]]), axis=0)
        beat_right_arm = argrelextrema(vel_right_arm[t_start*pose_fps:t_end*pose_fps], np.less, order=self.order)
        beat_right_shoulder = argrelextrema(vel_right_shoulder[t_start*pose_fps:t_end*pose_fps], np.less, order=self.order)
        beat_right_wrist = argrelextrema(vel_right_wrist[t_start*pose_fps:t_end*pose_fps], np.less, order=self.order)
        vel_left_shoulder = np.linalg.norm(np.array([vel[:, 9], vel[:, 10], vel[:, 11]]), axis=0)
        vel_left_arm = np.linalg.norm(np.array([vel[:, 12], vel[:, 13], vel[:, 14]]), axis=0)
        vel_left_wrist = np.linalg.norm(np.array([vel[:, 15], vel[:, 16], vel[:, 17]]), axis=0)
        beat_left_arm = argrelextrema(vel_left_arm, np.less, order=self.order)
        beat_left_shoulder = argrelextrema(vel_left_shoulder, np.less, order=self.order)
        beat_left_wrist = argrelextrema(vel_left_wrist, np.less, order=self.order)
        return beat_right_arm, beat_right_shoulder, beat_right_wrist, beat_left_arm, beat_left_shoulder, beat_left_wrist
# [scripts/BEAT_2022/utils/metric.py:143-175]
    @staticmethod
    def motion_frames2time(vel, offset, pose_fps):
        time_vel = vel[0]/pose_fps + offset 
        return time_vel    
    
    @staticmethod
    def GAHR(a, b, sigma):
        dis_all_a2b = 0
        dis_all_b2a = 0
        for b_each in b:
            l2_min = np.inf
            for a_each in a:
                l2_dis = abs(a_each - b_each)
                if l2_dis < l2_min:
                    l2_min = l2_dis
            dis_all_b2a += math.exp(-(l2_min**2)/(2*sigma**2))
        dis_all_b2a /= len(b)
        return dis_all_b2a 

    def calculate_align(self, onset_raw, onset_bt, onset_bt_rms, beat_right_arm, beat_right_shoulder, beat_right_wrist, beat_left_arm, beat_left_shoulder, beat_left_wrist, pose_fps=15):
        # more stable solution
        # avg_dis_all_b2a = 0
        # for audio_beat in [onset_raw, onset_bt, onset_bt_rms]:
        #     for pose_beat in [beat_right_arm, beat_right_shoulder, beat_right_wrist, beat_left_arm, beat_left_shoulder, beat_left_wrist]:
        #         audio_bt = librosa.frames_to_time(audio_beat)
        #         pose_bt = self.motion_frames2time(pose_beat, 0, pose_fps)
        #         dis_all_b2a = self.GAHR(pose_bt, audio_bt, self.sigma)
        #         avg_dis_all_b2a += dis_all_b2a
        # avg_dis_all_b2a /= 18
        audio_bt = librosa.frames_to_time(onset_bt_rms)
        pose_bt = self.motion_frames2time(beat_right_wrist, 0, pose_fps)
        avg_dis_all_b2a = self.GAHR(pose_bt, audio_bt, self.sigma)
        return avg_dis_all_b2a  
'''),
    # PantoMatrix, BEAT_2022: FIDCalculator's two static methods (the same code, modulo commented-out
    # prints, is at scripts/EMAGE_2024/dataloaders/data_tools.py:1555-1621).
    "fid_calculator": ("PantoMatrix", r'''
# [scripts/BEAT_2022/dataloaders/data_tools.py:360-360]
class FIDCalculator(object):
# [scripts/BEAT_2022/dataloaders/data_tools.py:416-482]
    @staticmethod
    def frechet_distance(samples_A, samples_B):
        A_mu = np.mean(samples_A, axis=0)
        A_sigma = np.cov(samples_A, rowvar=False)
        B_mu = np.mean(samples_B, axis=0)
        B_sigma = np.cov(samples_B, rowvar=False)
        try:
            frechet_dist = FIDCalculator.calculate_frechet_distance(A_mu, A_sigma, B_mu, B_sigma)
        except ValueError:
            frechet_dist = 1e+10
        return frechet_dist


    @staticmethod
    def calculate_frechet_distance(mu1, sigma1, mu2, sigma2, eps=1e-6):
        """ from https://github.com/mseitzer/pytorch-fid/blob/master/fid_score.py """
        """Numpy implementation of the Frechet Distance.
        The Frechet distance between two multivariate Gaussians X_1 ~ N(mu_1, C_1)
        and X_2 ~ N(mu_2, C_2) is
                d^2 = ||mu_1 - mu_2||^2 + Tr(C_1 + C_2 - 2*sqrt(C_1*C_2)).
        Stable version by Dougal J. Sutherland.
        Params:
        -- mu1   : Numpy array containing the activations of a layer of the
                    inception net (like returned by the function 'get_predictions')
                    for generated samples.
        -- mu2   : The sample mean over activations, precalculated on an
                    representative data set.
        -- sigma1: The covariance matrix over activations for generated samples.
        -- sigma2: The covariance matrix over activations, precalculated on an
                    representative data set.
        Returns:
        --   : The Frechet Distance.
        """

        mu1 = np.atleast_1d(mu1)
        mu2 = np.atleast_1d(mu2)

        sigma1 = np.atleast_2d(sigma1)
        sigma2 = np.atleast_2d(sigma2)

        assert mu1.shape == mu2.shape, \
            'Training and test mean vectors have different lengths'
        assert sigma1.shape == sigma2.shape, \
            'Training and test covariances have different dimensions'

        diff = mu1 - mu2

        # Product might be almost singular
        covmean, _ = linalg.sqrtm(sigma1.dot(sigma2), disp=False)
        if not np.isfinite(covmean).all():
            msg = ('fid calculation produces singular product; '
                    'adding %s to diagonal of cov estimates') % eps
            print(msg)
            offset = np.eye(sigma1.shape[0]) * eps
            covmean = linalg.sqrtm((sigma1 + offset).dot(sigma2 + offset))

        # Numerical error might give slight imaginary component
        if np.iscomplexobj(covmean):
            if not np.allclose(np.diagonal(covmean).imag, 0, atol=1e-3):
                m = np.max(np.abs(covmean.imag))
                raise ValueError('Imaginary component {}'.format(m))
            covmean = covmean.real

        tr_covmean = np.trace(covmean)

        return (diff.dot(diff) + np.trace(sigma1) +
                np.trace(sigma2) - 2 * tr_covmean)
'''),
    # Bailando: the velocity / acceleration helpers the kinetic features use.
    "bailando_feature_utils": ("Bailando", r'''
# [utils/features/utils.py:103-183]
def calc_average_velocity(positions, i, joint_idx, sliding_window, frame_time):
    current_window = 0
    average_velocity = np.zeros(len(positions[0][joint_idx]))
    for j in range(-sliding_window, sliding_window + 1):
        if i + j - 1 < 0 or i + j >= len(positions):
            continue
        average_velocity += (
            positions[i + j][joint_idx] - positions[i + j - 1][joint_idx]
        )
        current_window += 1
    return np.linalg.norm(average_velocity / (current_window * frame_time))


def calc_average_acceleration(
    positions, i, joint_idx, sliding_window, frame_time
):
    current_window = 0
    average_acceleration = np.zeros(len(positions[0][joint_idx]))
    for j in range(-sliding_window, sliding_window + 1):
        if i + j - 1 < 0 or i + j + 1 >= len(positions):
            continue
        v2 = (
            positions[i + j + 1][joint_idx] - positions[i + j][joint_idx]
        ) / frame_time
        v1 = (
            positions[i + j][joint_idx]
            - positions[i + j - 1][joint_idx] / frame_time
        )
        average_acceleration += (v2 - v1) / frame_time
        current_window += 1
    return np.linalg.norm(average_acceleration / current_window)


def calc_average_velocity_horizontal(
    positions, i, joint_idx, sliding_window, frame_time, up_vec="z"
):
    current_window = 0
    average_velocity = np.zeros(len(positions[0][joint_idx]))
    for j in range(-sliding_window, sliding_window + 1):
        if i + j - 1 < 0 or i + j >= len(positions):
            continue
        average_velocity += (
            positions[i + j][joint_idx] - positions[i + j - 1][joint_idx]
        )
        current_window += 1
    if up_vec == "y":
        average_velocity = np.array(
            [average_velocity[0], average_velocity[2]]
        ) / (current_window * frame_time)
    elif up_vec == "z":
        average_velocity = np.array(
            [average_velocity[0], average_velocity[1]]
        ) / (current_window * frame_time)
    else:
        raise NotImplementedError
    return np.linalg.norm(average_velocity)


def calc_average_velocity_vertical(
    positions, i, joint_idx, sliding_window, frame_time, up_vec
):
    current_window = 0
    average_velocity = np.zeros(len(positions[0][joint_idx]))
    for j in range(-sliding_window, sliding_window + 1):
        if i + j - 1 < 0 or i + j >= len(positions):
            continue
        average_velocity += (
            positions[i + j][joint_idx] - positions[i + j - 1][joint_idx]
        )
        current_window += 1
    if up_vec == "y":
        average_velocity = np.array([average_velocity[1]]) / (
            current_window * frame_time
        )
    elif up_vec == "z":
        average_velocity = np.array([average_velocity[2]]) / (
            current_window * frame_time
        )
    else:
        raise NotImplementedError
    return np.linalg.norm(average_velocity)
'''),
    # Bailando: kinetic features (calls feat_utils.*).
    "bailando_kinetic": ("Bailando", r'''
# [utils/features/kinetic.py:36-111]
def extract_kinetic_features(positions):
    assert len(positions.shape) == 3  # (seq_len, n_joints, 3) 
    features = KineticFeatures(positions)
    kinetic_feature_vector = []
    for i in range(positions.shape[1]):
        feature_vector = np.hstack(
            [
                features.average_kinetic_energy_horizontal(i),
                features.average_kinetic_energy_vertical(i),
                features.average_energy_expenditure(i),
            ]
        )
        kinetic_feature_vector.extend(feature_vector)
    kinetic_feature_vector = np.array(kinetic_feature_vector, dtype=np.float32)
    return kinetic_feature_vector


class KineticFeatures:
    def __init__(
        self, positions, frame_time=1./60, up_vec="y", sliding_window=2
    ):
        self.positions = positions
        self.frame_time = frame_time
        self.up_vec = up_vec
        self.sliding_window = sliding_window

    def average_kinetic_energy(self, joint):
        average_kinetic_energy = 0
        for i in range(1, len(self.positions)):
            average_velocity = feat_utils.calc_average_velocity(
                self.positions, i, joint, self.sliding_window, self.frame_time
            )
            average_kinetic_energy += average_velocity ** 2
        average_kinetic_energy = average_kinetic_energy / (
            len(self.positions) - 1.0
        )
        return average_kinetic_energy

    def average_kinetic_energy_horizontal(self, joint):
        val = 0
        for i in range(1, len(self.positions)):
            average_velocity = feat_utils.calc_average_velocity_horizontal(
                self.positions,
                i,
                joint,
                self.sliding_window,
                self.frame_time,
                self.up_vec,
            )
            val += average_velocity ** 2
        val = val / (len(self.positions) - 1.0)
        return val

    def average_kinetic_energy_vertical(self, joint):
        val = 0
        for i in range(1, len(self.positions)):
            average_velocity = feat_utils.calc_average_velocity_vertical(
                self.positions,
                i,
                joint,
                self.sliding_window,
                self.frame_time,
                self.up_vec,
            )
            val += average_velocity ** 2
        val = val / (len(self.positions) - 1.0)
        return val

    def average_energy_expenditure(self, joint):
        val = 0.0
        for i in range(1, len(self.positions)):
            val += feat_utils.calc_average_acceleration(
                self.positions, i, joint, self.sliding_window, self.frame_time
            )
        val = val / (len(self.positions) - 1.0)
        return val
'''),
    # Bailando: feature normalisation, FID and diversity.
    "bailando_metrics": ("Bailando", r'''
# [utils/metrics_new.py:9-13]
def normalize(feat, feat2):
    mean = feat.mean(axis=0)
    std = feat.std(axis=0)
    
    return (feat - mean) / (std + 1e-10), (feat2 - mean) / (std + 1e-10)
# [utils/metrics_new.py:93-129]
def calc_fid(kps_gen, kps_gt):

    print(kps_gen.shape)
    print(kps_gt.shape)

    # kps_gen = kps_gen[:20, :]

    mu_gen = np.mean(kps_gen, axis=0)
    sigma_gen = np.cov(kps_gen, rowvar=False)

    mu_gt = np.mean(kps_gt, axis=0)
    sigma_gt = np.cov(kps_gt, rowvar=False)

    mu1,mu2,sigma1,sigma2 = mu_gen, mu_gt, sigma_gen, sigma_gt

    diff = mu1 - mu2
    eps = 1e-5
    # Product might be almost singular
    covmean, _ = linalg.sqrtm(sigma1.dot(sigma2), disp=False)
    if not np.isfinite(covmean).all():
        msg = ('fid calculation produces singular product; '
               'adding %s to diagonal of cov estimates') % eps
        print(msg)
        offset = np.eye(sigma1.shape[0]) * eps
        covmean = linalg.sqrtm((sigma1 + offset).dot(sigma2 + offset))

    # Numerical error might give slight imaginary component
    if np.iscomplexobj(covmean):
        if not np.allclose(np.diagonal(covmean).imag, 0, atol=1e-3):
            m = np.max(np.abs(covmean.imag))
            # raise ValueError('Imaginary component {}'.format(m))
            covmean = covmean.real

    tr_covmean = np.trace(covmean)

    return (diff.dot(diff) + np.trace(sigma1)
            + np.trace(sigma2) - 2 * tr_covmean)
# [utils/metrics_new.py:138-149]
def calculate_avg_distance(feature_list, mean=None, std=None):
    feature_list = np.stack(feature_list)
    n = feature_list.shape[0]
    # normalize the scale
    if (mean is not None) and (std is not None):
        feature_list = (feature_list - mean) / std
    dist = 0
    for i in range(n):
        for j in range(i + 1, n):
            dist += np.linalg.norm(feature_list[i] - feature_list[j])
    dist /= (n * n - n) / 2
    return dist
'''),
}


def load_upstream(name, **module_globals):
    """Execs one verbatim block in a fresh namespace holding the names its file imported."""
    _, text = UPSTREAM_BLOCKS[name]
    namespace = dict(module_globals)
    exec(compile(text, f"<upstream {name}>", "exec"), namespace)
    return namespace


def _git_show(mirror, commit, path):
    return subprocess.run(["git", "-C", str(mirror), "show", f"{commit}:{path}"], check=True,
                          capture_output=True, text=True).stdout.split("\n")


def verify_upstream_blocks():
    """Every '# [path:a-b]' segment must equal lines a..b of path at the pinned commit."""
    report = []
    for name, (repo, text) in UPSTREAM_BLOCKS.items():
        mirror = MIRRORS[repo]
        if not mirror.exists():
            report.append(f"{name}: mirror {mirror} absent, embedded copy not re-checked")
            continue
        segments, current = [], None
        for line in text.strip("\n").split("\n"):
            if line.startswith("# [") and line.endswith("]"):
                path, span = line[3:-1].rsplit(":", 1)
                a, b = (int(v) for v in span.split("-"))
                current = (path, a, b, [])
                segments.append(current)
            else:
                current[3].append(line)
        for path, a, b, lines in segments:
            upstream = _git_show(mirror, COMMITS[repo], path)[a - 1:b]
            if [s.rstrip() for s in upstream] != [s.rstrip() for s in lines]:
                raise SystemExit(f"embedded block {name} differs from {repo}:{path}:{a}-{b}")
        report.append(f"{name}: matches {repo}@{COMMITS[repo][:8]} "
                      + ", ".join(f"{p}:{a}-{b}" for p, a, b, _ in segments))
    return report


# ==================================================================================================
# librosa: the real code of each pinned version, one version per fresh interpreter.
# ==================================================================================================

class LibrosaTrace:
    """Records what the upstream code's librosa calls computed, changing nothing.

    Wraps two functions of the real module: onset.onset_strength (onset_detect calls it through
    the onset module's globals) and util.peak_pick (onset_detect calls `util.peak_pick`). The
    wrappers copy the returned envelope, and the normalised envelope, parameters and peaks that
    onset_detect hands to peak_pick, then return librosa's own results untouched. `trace` holds
    envelope, normalised_envelope, onset_frames and peak_params (the window lengths as peak_pick
    uses them, i.e. after its own ceil() cast, and delta).
    """

    PEAK_KEYS = ("pre_max", "post_max", "pre_avg", "post_avg", "wait")

    def __init__(self, librosa):
        self.librosa, self.trace, self.calls = librosa, {}, collections.Counter()
        onset_strength, peak_pick = librosa.onset.onset_strength, librosa.util.peak_pick

        def traced_onset_strength(*args, **kwargs):
            env = onset_strength(*args, **kwargs)
            self.calls["onset_strength"] += 1
            self.trace["envelope"] = np.array(env, copy=True)
            return env

        def traced_peak_pick(x, **kwargs):
            self.trace["normalised_envelope"] = np.array(x, copy=True)
            peaks = peak_pick(x, **kwargs)
            self.calls["peak_pick"] += 1
            params = {k: int(np.ceil(kwargs[k])) for k in self.PEAK_KEYS}
            assert all(params[k] == kwargs[k] for k in self.PEAK_KEYS), kwargs  # integral already
            self.trace.update(onset_frames=np.array(peaks, dtype=int),
                              peak_params=dict(params, delta=kwargs["delta"]))
            return peaks

        librosa.onset.onset_strength = traced_onset_strength
        librosa.util.peak_pick = traced_peak_pick

    def result(self):
        """The trace, after checking the upstream code made each traced call exactly once."""
        assert self.calls == {"onset_strength": 1, "peak_pick": 1}, self.calls
        return dict(self.trace)


def _librosa_worker(src, tag, task, *args):
    """Runs in a fresh interpreter: import librosa `tag` from `src`, then task(librosa, *args)."""
    librosa = librosa_source.import_librosa(src, tag)
    return globals()[task](librosa, *args)


def run_with_librosa(jobs):
    """jobs: [(librosa source folder, tag, task name, args)] -> task results, in order. Every job
    gets its own spawned interpreter (so one librosa per process); they run concurrently."""
    spawn = multiprocessing.get_context("spawn")
    pools = [concurrent.futures.ProcessPoolExecutor(1, mp_context=spawn) for _ in jobs]
    try:
        futures = [pool.submit(_librosa_worker, str(src), tag, task, *args)
                   for pool, (src, tag, task, args) in zip(pools, jobs)]
        return [f.result() for f in futures]
    finally:
        for pool in pools:
            pool.shutdown()


def peak_pick_loop(librosa, envelopes):
    """librosa >= 0.10.2's peak_pick (the per-frame loop casg implements) on each envelope."""
    return {label: np.asarray(librosa.util.peak_pick(np.array(env), **params), dtype=int)
            for label, (env, params) in envelopes.items()}


def check_peak_pick_against_loop(src, envelopes):
    """librosa 0.8.0 / 0.10.1 peak-pick with scipy maximum / uniform filters; casg uses the
    per-frame loop of 0.10.2+. Run 0.10.2.post1's own peak_pick on the pinned versions'
    normalised envelopes: same peaks as the pinned versions found?"""
    if src is None:
        return (f"librosa {LOOP_LIBROSA} not available: pinned peak_pick (scipy filters) not "
                "cross-checked against the per-frame loop")
    inputs = {label: (env, params) for label, (env, params, _) in envelopes.items()}
    (loop,) = run_with_librosa([(src, LOOP_LIBROSA, "peak_pick_loop", (inputs,))])
    for label, (_, _, pinned) in envelopes.items():
        if not np.array_equal(loop[label], pinned):
            raise SystemExit(f"peak_pick mismatch on {label}: librosa {LOOP_LIBROSA} {loop[label]} "
                             f"vs pinned {pinned}")
    return (f"librosa {LOOP_LIBROSA} peak_pick (per-frame loop) == the pinned versions' peak_pick "
            "(scipy filters) on " + ", ".join(envelopes))


# ==================================================================================================
# Inputs: BVH -> channel rows and world joint positions; WAV -> float samples.
# ==================================================================================================

def parse_bvh(path):
    """Joints (name, parent, offset, channels) in file order, frame rows [T, C], frame time."""
    tokens = pathlib.Path(path).read_text().split()
    joints, stack, i = [], [], 0
    while tokens[i] != "MOTION":
        tok = tokens[i]
        if tok in ("ROOT", "JOINT"):
            joints.append(dict(name=tokens[i + 1], parent=stack[-1] if stack else -1,
                               offset=np.zeros(3), channels=[]))
            stack.append(len(joints) - 1)
            i += 2
        elif tok == "End":  # End Site: not a joint; its braces are tracked with a placeholder
            stack.append(None)
            i += 2
        elif tok == "OFFSET":
            if stack[-1] is not None:
                joints[stack[-1]]["offset"] = np.array([float(v) for v in tokens[i + 1:i + 4]])
            i += 4
        elif tok == "CHANNELS":
            n = int(tokens[i + 1])
            joints[stack[-1]]["channels"] = tokens[i + 2:i + 2 + n]
            i += 2 + n
        elif tok == "}":
            stack.pop()
            i += 1
        else:  # "{" and "HIERARCHY"
            i += 1
    assert tokens[i + 1] == "Frames:" and tokens[i + 3:i + 5] == ["Frame", "Time:"]
    frames, frame_time = int(tokens[i + 2]), float(tokens[i + 5])
    values = np.array(tokens[i + 6:], dtype=np.float64)
    rows = values.reshape(frames, sum(len(j["channels"]) for j in joints))
    return joints, rows, frame_time


def axis_rotation(axis, degrees):
    """[T, 3, 3] rotation about x / y / z acting on column vectors."""
    a = np.radians(degrees)
    c, s = np.cos(a), np.sin(a)
    m = np.zeros(a.shape + (3, 3))
    i, j = {"X": (1, 2), "Y": (2, 0), "Z": (0, 1)}[axis]
    k = 3 - i - j
    m[:, k, k] = 1.0
    m[:, i, i], m[:, i, j], m[:, j, i], m[:, j, j] = c, -s, s, c
    return m


def forward_kinematics(joints, rows):
    """World positions [T, J, 3] in the file's units.

    BVH convention: local rotation = product of the rotation channels in channel order (ZYX ->
    Rz @ Ry @ Rx), world rotation = parent world @ local; the joint sits at parent position +
    parent world rotation @ translation, the translation being OFFSET unless the joint has position
    channels, which then replace it.
    """
    T = rows.shape[0]
    world_rot = np.zeros((len(joints), T, 3, 3))
    world_pos = np.zeros((len(joints), T, 3))
    col = 0
    for j, joint in enumerate(joints):
        local = np.broadcast_to(np.eye(3), (T, 3, 3)).copy()
        translation = np.broadcast_to(joint["offset"], (T, 3)).copy()
        for ch in joint["channels"]:
            values = rows[:, col]
            col += 1
            if ch.endswith("rotation"):
                local = local @ axis_rotation(ch[0], values)
            else:
                translation[:, "XYZ".index(ch[0])] = values
        p = joint["parent"]
        if p < 0:
            world_rot[j], world_pos[j] = local, translation
        else:
            world_rot[j] = world_rot[p] @ local
            world_pos[j] = world_pos[p] + np.einsum("tab,tb->ta", world_rot[p], translation)
    return world_pos.transpose(1, 0, 2)


def read_wav(path):
    """librosa.load(sr=None) of 16-bit PCM: int16 / 32768 as float32 (libsndfile's scaling)."""
    sr, x = scipy.io.wavfile.read(path)
    assert x.dtype == np.int16 and x.ndim == 1
    return sr, x.astype(np.float32) / 32768.0


# ==================================================================================================
# EMAGE_2024 BeatAlign.
# ==================================================================================================

def central_difference_speed(pos, fps):
    """[T, J] speeds as PM:E/dataloaders/beat_sep_lower.py:181-193 and metric.py:98-109 compute
    them: forward difference at frame 0, central inside, backward at the end, L2 over xyz."""
    dt = 1 / fps
    vel = np.concatenate([(pos[1:2] - pos[:1]) / dt, (pos[2:] - pos[:-2]) / (2 * dt),
                          (pos[-1:] - pos[-2:-1]) / dt])
    return np.linalg.norm(vel, axis=2)


def emage_alignmenter(librosa, mmae):
    """PM:E/train.py:147-149, with our 13 joints passed directly (upper_body = all of them)."""
    ns = load_upstream("emage_alignment", librosa=librosa, np=np, math=math, argrelextrema=argrelextrema)
    return ns["alignment"](sigma=0.3, order=7, mmae=mmae, upper_body=list(range(len(UPPER_BODY))))


def emage_audio_onsets(alignmenter, in_audio_eval, n):
    """PM:E/emage_trainer.py:773-774 (audio_sr 16000, pose_fps 30); onset times in seconds."""
    audio_sr, pose_fps = AUDIO_SR, FPS
    a_offset = int(EMAGE_ALIGN_MASK * (audio_sr / pose_fps))
    return alignmenter.load_audio(in_audio_eval[:int(audio_sr / pose_fps * n)], a_offset,
                                  len(in_audio_eval) - a_offset, True)


def emage_score(alignmenter, onset_bt, joints_rec):
    """PM:E/emage_trainer.py:775-777 and 815 for a single sequence; returns (BC, beat lists)."""
    n = joints_rec.shape[0]
    beat_vel = alignmenter.load_pose(joints_rec, EMAGE_ALIGN_MASK, n - EMAGE_ALIGN_MASK, 30, True)
    align = alignmenter.calculate_align(onset_bt, beat_vel, 30) * (n - 2 * EMAGE_ALIGN_MASK)
    return align / (n - 2 * 1 * EMAGE_ALIGN_MASK), beat_vel


def emage_corrected_beats(joints_rec, mmae, order=7, threshold=0.3):
    """Not upstream: the speed mask read at the absolute frame (c + mask) the candidate came from."""
    vel = central_difference_speed(joints_rec.reshape(len(joints_rec), -1, 3), FPS) / mmae
    n, m = vel.shape[0], EMAGE_ALIGN_MASK
    beats = []
    for j in range(vel.shape[1]):
        candidates = argrelextrema(vel[m:n - m, j], np.less, order=order)[0]
        beats.append(np.array([c for c in candidates if vel[c + m, j] > threshold], dtype=int))
    return beats


def emage_corrected_score(alignmenter, onset_bt, beats):
    scores = [alignmenter.GAHR(alignmenter.motion_frames2time(b, 0, FPS), onset_bt, alignmenter.sigma)
              for b in beats]
    return sum(scores) / len(scores)


# ==================================================================================================
# BEAT_2022 BeatAlign.
# ==================================================================================================

def beat2022_alignmenter(librosa):
    """PM:B/test.py:75."""
    ns = load_upstream("beat_alignment", librosa=librosa, np=np, math=math, argrelextrema=argrelextrema)
    return ns["alignment"](sigma=0.3, order=2)


def beat2022_audio(alignmenter, in_audio):
    """PM:B/test.py:206: (onset_raw, onset_bt, onset_bt_rms) in frames of the 10 s..500 s slice."""
    return alignmenter.load_audio(in_audio.reshape(-1), BEAT_T_START, BEAT_T_END, True)


def beat2022_score(alignmenter, audio_onsets, rows_30fps):
    """PM:B/test.py:207-208 on BVH channel rows taken at 15 fps (frames 0, 2, 4, ...)."""
    out_final = rows_30fps[::2]
    beats = alignmenter.load_pose(out_final, BEAT_T_START, BEAT_T_END, BEAT_POSE_FPS, True)
    return alignmenter.calculate_align(*audio_onsets, *beats, BEAT_POSE_FPS), beats


# ==================================================================================================
# Decision margins: how close the golden's discrete decisions are to flipping (for C++ tolerances).
# ==================================================================================================

def onset_threshold_margin(normalised_env, pre_max, post_max, pre_avg, post_avg, delta, wait):
    """Smallest |x[n] - (local mean + delta)| over frames that pass the local-max test."""
    x, N, best = normalised_env, len(normalised_env), np.inf
    for n in range(N):
        if x[n] == x[max(0, n - pre_max):min(n + post_max, N)].max():
            best = min(best, abs(x[n] - x[max(0, n - pre_avg):min(n + post_avg, N)].mean() - delta))
    return best


def argrelextrema_margin(v, order):
    """Smallest relative gap |v[i] - v[k]| / |v[i]| among the comparisons that decide whether i is a
    strict local minimum (all of them for minima; the single failing one for near-misses), plus the
    number of exact neighbour ties (those decide by equality, which float32 may break or create)."""
    n, best, ties = len(v), np.inf, 0
    for i in range(n):
        gaps = []
        for s in range(1, order + 1):
            for k in (min(max(i - s, 0), n - 1), min(max(i + s, 0), n - 1)):  # mode='clip'
                gaps.append(v[k] - v[i])
                ties += int(k != i and v[k] == v[i])
        gaps = np.array(gaps)
        failing = gaps[gaps <= 0]
        if len(failing) == 0:
            best = min(best, gaps.min() / max(abs(v[i]), 1e-300))
        elif len(failing) == 1 and failing[0] != 0:
            best = min(best, -failing[0] / max(abs(v[i]), 1e-300))
    return best, ties


# ==================================================================================================
# Bailando kinetic features, FID_k and diversity.
# ==================================================================================================

def bailando_kinetic_namespace(frame_time):
    utils_ns = load_upstream("bailando_feature_utils", np=np)
    kin = load_upstream("bailando_kinetic", np=np, feat_utils=types.SimpleNamespace(**utils_ns))
    # extract_kinetic_features() builds KineticFeatures(positions) with the 1/60 s default; give
    # it our frame time without touching the verbatim text.
    kin["KineticFeatures"] = functools.partial(kin["KineticFeatures"], frame_time=frame_time)
    return kin


def windowed_kinetic_features(extract, pos_m, root_m):
    """Windows k = frames [15k, 15k + 120), k = 0..(T - 120) // 15, each -> 39 float32 values.

    Each window is a Bailando sequence: calc_and_save_feats (utils/metrics_new.py:163-167)
    subtracts the root joint's frame-0 position from every joint before extracting, which
    matters because the expenditure's precedence bug reads absolute positions."""
    starts = range(0, pos_m.shape[0] - KINETIC_WINDOW + 1, KINETIC_STRIDE)
    return np.stack([extract(pos_m[s:s + KINETIC_WINDOW] - root_m[s]) for s in starts])


def bailando_scores(metrics, gen, ref):
    """metrics_new.py:58, 80, 83-85: normalise by the reference, FID (real part), diversities."""
    with contextlib.redirect_stdout(io.StringIO()):  # calc_fid prints the shapes
        ref_n, gen_n = metrics["normalize"](ref, gen)
        fid = metrics["calc_fid"](gen_n, ref_n)
    return dict(fid=float(np.real(fid)), fid_imag=float(np.imag(fid)),
                div_gen=float(metrics["calculate_avg_distance"](gen_n)),
                div_ref=float(metrics["calculate_avg_distance"](ref_n)))


# ==================================================================================================
# Frechet distance (BEAT_2022 FGD's formula) on synthetic feature sets.
# ==================================================================================================

def frechet_inputs():
    """Seeded float32 sets: well-conditioned, rank-deficient, identical."""
    rng = np.random.default_rng(20240917)
    mix_a = np.eye(8) + 0.4 * rng.standard_normal((8, 8))
    mix_b = np.diag(np.linspace(0.5, 2.0, 8)) + 0.3 * rng.standard_normal((8, 8))
    well_a = rng.standard_normal((300, 8)) @ mix_a + np.linspace(-1.0, 1.0, 8)
    well_b = rng.standard_normal((250, 8)) @ mix_b + 0.25
    rank_a = rng.standard_normal((5, 16))
    rank_b = 1.5 * rng.standard_normal((7, 16)) + 0.5
    same = rng.standard_normal((64, 8)) @ mix_a
    sets = dict(well=(well_a, well_b), rank=(rank_a, rank_b), same=(same, same.copy()))
    return {k: (a.astype(np.float32), b.astype(np.float32)) for k, (a, b) in sets.items()}


def frechet_exact(a, b):
    """Not upstream: tr sqrt(S1 S2) from the eigenvalues of sqrt(S1) S2 sqrt(S1) (symmetric PSD),
    to show how far scipy's sqrtm (the golden) is from the exact value."""
    s1, s2 = np.cov(a, rowvar=False), np.cov(b, rowvar=False)
    w, v = np.linalg.eigh(s1)
    r1 = (v * np.sqrt(np.clip(w, 0, None))) @ v.T
    tr = np.sqrt(np.clip(np.linalg.eigvalsh(r1 @ s2 @ r1), 0, None)).sum()
    d = a.mean(0) - b.mean(0)
    return float(d @ d + np.trace(s1) + np.trace(s2) - 2 * tr)


def frechet_golden(fid_calculator, a, b):
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        d = fid_calculator.frechet_distance(a, b)
    return dict(distance=float(d), eps_fallback="singular product" in out.getvalue(),
                distance_exact_eigh=frechet_exact(a, b), shape_a=list(a.shape), shape_b=list(b.shape))


# ==================================================================================================
# Fixture writing.
# ==================================================================================================

def to_jsonable(x):
    if isinstance(x, dict):
        return {str(k): to_jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, np.ndarray)):
        return [to_jsonable(v) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x)  # repr of a float64 round-trips: full precision
    return x


def dump_json(obj, indent=0):
    """JSON with one line per scalar list (readable diffs, small files)."""
    pad = " " * (indent + 1)
    if isinstance(obj, dict):
        items = [f'{pad}{json.dumps(k)}: {dump_json(v, indent + 1)}' for k, v in obj.items()]
        return "{\n" + ",\n".join(items) + "\n" + " " * indent + "}"
    if isinstance(obj, list) and any(isinstance(v, (dict, list)) for v in obj):
        return "[\n" + ",\n".join(pad + dump_json(v, indent + 1) for v in obj) + "\n" + " " * indent + "]"
    return json.dumps(obj)


def write_json(path, obj):
    path.write_text(dump_json(to_jsonable(obj)) + "\n")


def sha256(path):
    return hashlib.sha256(pathlib.Path(path).read_bytes()).hexdigest()


def rolled(x, frames):
    """The motion delayed by `frames` (wrapping around), as the controls define it."""
    return np.roll(x, frames, axis=0)


def delay_frames(seconds):
    return round(float(seconds) * FPS)


def peak_args(trace):
    return {k: v for k, v in trace["peak_params"].items() if k != "delta"}


def load_take():
    """ZEGGS take -> (joint names, channel rows [T, 228], world positions [T, 75, 3] in cm, audio)."""
    joints, rows, frame_time = parse_bvh(BVH_PATH)
    assert abs(frame_time - 1 / FPS) < 1e-6, frame_time
    sr, audio = read_wav(WAV_PATH)
    assert sr == AUDIO_SR
    return joints, rows, forward_kinematics(joints, rows), audio


def beat_slot_joint(joints):
    """The joint whose three rotation channels are row[36:39] (BEAT's "right_wrist" slot)."""
    first_channel = np.cumsum([0] + [len(j["channels"]) for j in joints])
    j = int(np.searchsorted(first_channel, BEAT_SLOT_FIRST_CHANNEL, side="right")) - 1
    assert first_channel[j] == BEAT_SLOT_FIRST_CHANNEL and len(joints[j]["channels"]) == 3
    return joints[j]["name"]


def emage_section(librosa, pos13_m, audio):
    """Runs in an interpreter holding librosa 0.10.1 (EMAGE_2024's pin)."""
    T = pos13_m.shape[0]
    m = EMAGE_ALIGN_MASK
    mmae = central_difference_speed(pos13_m, FPS).mean(axis=0)  # the take is its own reference
    recorder = LibrosaTrace(librosa)
    alignmenter = emage_alignmenter(librosa, mmae)
    onset_times = emage_audio_onsets(alignmenter, audio, T)
    trace = recorder.result()
    joints_rec = pos13_m.reshape(T, -1)  # (n, 13 * 3), like EMAGE's joints_rec (n, 55 * 3)
    score, beats = emage_score(alignmenter, onset_times, joints_rec)
    beats_corrected = emage_corrected_beats(joints_rec, mmae)

    speeds = central_difference_speed(pos13_m, FPS) / mmae
    candidates = [argrelextrema(speeds[m:T - m, j], np.less, order=7)[0] for j in range(13)]
    extrema = [argrelextrema_margin(speeds[m:T - m, j], 7) for j in range(13)]
    margins = dict(
        onset_threshold=onset_threshold_margin(trace["normalised_envelope"], delta=0.07, **peak_args(trace)),
        speed_mask_quirk=min(abs(speeds[c, j] - 0.3) for j in range(13) for c in candidates[j]),
        speed_mask_corrected=min(abs(speeds[c + m, j] - 0.3) for j in range(13) for c in candidates[j]),
        argrelextrema_rel_gap=min(gap for gap, _ in extrema),
        argrelextrema_exact_ties=sum(ties for _, ties in extrema))
    section = dict(
        joints=UPPER_BODY, mmae=mmae, mask=m, order=7, threshold=0.3, sigma=0.3,
        audio_slice=[m * AUDIO_SR // FPS, min(int(AUDIO_SR / FPS * T), len(audio) - m * AUDIO_SR // FPS)],
        peak_params=trace["peak_params"], onset_frames=trace["onset_frames"], onset_times=onset_times,
        envelope=trace["envelope"],
        beats=dict(zip(UPPER_BODY, beats)), beats_corrected=dict(zip(UPPER_BODY, beats_corrected)),
        score=score, score_corrected=emage_corrected_score(alignmenter, onset_times, beats_corrected),
        delayed={d: emage_score(alignmenter, onset_times, rolled(joints_rec, delay_frames(d)))[0]
                 for d in DELAYS_S},
        reversed=emage_score(alignmenter, onset_times, joints_rec[::-1].copy())[0],
        margins=margins)
    return section, trace


def beat2022_section(librosa, rows, audio, slot_joint):
    """Runs in an interpreter holding librosa 0.8.0 (BEAT_2022's pin)."""
    recorder = LibrosaTrace(librosa)
    alignmenter = beat2022_alignmenter(librosa)
    audio_onsets = beat2022_audio(alignmenter, audio)
    trace = recorder.result()
    onset_raw, _, onset_bt_rms = audio_onsets
    score, beats = beat2022_score(alignmenter, audio_onsets, rows)

    rows15 = rows[::2]
    slot_speed = np.linalg.norm(rows15[1:, 36:39] - rows15[:-1, 36:39], axis=1)
    pose_slice = [BEAT_T_START * BEAT_POSE_FPS, BEAT_T_END * BEAT_POSE_FPS]
    gap, ties = argrelextrema_margin(slot_speed[pose_slice[0]:pose_slice[1]], 2)
    margins = dict(
        onset_threshold=onset_threshold_margin(trace["normalised_envelope"], delta=0.07, **peak_args(trace)),
        argrelextrema_rel_gap=gap, argrelextrema_exact_ties=ties)
    section = dict(
        slot_first_channel=BEAT_SLOT_FIRST_CHANNEL, slot_joint=slot_joint, pose_fps=BEAT_POSE_FPS,
        order=2, sigma=0.3, audio_slice=[BEAT_T_START * AUDIO_SR, BEAT_T_END * AUDIO_SR],
        pose_slice=pose_slice, peak_params=trace["peak_params"],
        envelope=trace["envelope"], onset_raw=onset_raw, rms=alignmenter.rms[0],
        onset_bt_rms=onset_bt_rms, audio_times=librosa.frames_to_time(onset_bt_rms),
        pose_minima=beats[2][0],  # beat_right_wrist, slice-relative 15 fps frames
        score=score,
        delayed={d: beat2022_score(alignmenter, audio_onsets, rolled(rows, delay_frames(d)))[0]
                 for d in DELAYS_S},
        reversed=beat2022_score(alignmenter, audio_onsets, rows[::-1].copy())[0],
        margins=margins)
    return section, trace


def kinetic_section(pos13_m, root_m):
    kin = bailando_kinetic_namespace(1 / FPS)
    metrics = load_upstream("bailando_metrics", np=np, linalg=scipy.linalg)
    ref = windowed_kinetic_features(kin["extract_kinetic_features"], pos13_m, root_m)
    gen = windowed_kinetic_features(kin["extract_kinetic_features"], rolled(pos13_m, KINETIC_SHIFT),
                                    rolled(root_m, KINETIC_SHIFT))
    np.save(OUT / "kinetic_features_reference.npy", ref)
    np.save(OUT / "kinetic_features_delayed60.npy", gen)
    # Upstream stacks float32 feature files, so normalisation runs in float32 (the golden); the
    # float64 path shows how much that matters.
    delayed, same = bailando_scores(metrics, gen, ref), bailando_scores(metrics, ref, ref)
    delayed64 = bailando_scores(metrics, gen.astype(np.float64), ref.astype(np.float64))
    same64 = bailando_scores(metrics, ref.astype(np.float64), ref.astype(np.float64))
    return dict(
        window=KINETIC_WINDOW, stride=KINETIC_STRIDE, windows=len(ref), frame_time=1 / FPS,
        sliding_window=2, up="y", units="m", joints=UPPER_BODY, shift_frames=KINETIC_SHIFT,
        features_first_window=ref[0], features_last_window=ref[-1],
        features_first_window_delayed60=gen[0],
        fid_k_delayed60=delayed["fid"], fid_k_self=same["fid"],
        div_k_reference=delayed["div_ref"], div_k_delayed60=delayed["div_gen"],
        float64_path=dict(fid_k_delayed60=delayed64["fid"], fid_k_self=same64["fid"],
                          div_k_reference=delayed64["div_ref"], div_k_delayed60=delayed64["div_gen"]),
        imag_parts=dict(fid_k_delayed60=delayed["fid_imag"], fid_k_self=same["fid_imag"]))


def frechet_section():
    """Writes the float32 inputs, reads them back as float64, runs FIDCalculator.frechet_distance."""
    fid_calculator = load_upstream("fid_calculator", np=np, linalg=scipy.linalg)["FIDCalculator"]
    cases = {}
    for case, (a, b) in frechet_inputs().items():
        files = {side: f"frechet_{case}_{side}.npy" for side in "ab"}
        np.save(OUT / files["a"], a)
        np.save(OUT / files["b"], b)
        a64, b64 = (np.load(OUT / files[side]).astype(np.float64) for side in "ab")
        cases[case] = dict(files, **frechet_golden(fid_calculator, a64, b64))
    return cases


def source_info(checks):
    return dict(commits=COMMITS, written_by="python3 tools/eval_reference.py",
                numpy=np.__version__, scipy=scipy.__version__, upstream_checks=checks)


def parse_args():
    parser = argparse.ArgumentParser(description="Writes the golden fixtures in tests/data/eval/.")
    for tag, use in ((EMAGE_LIBROSA, "EMAGE_2024's pin"), (BEAT_LIBROSA, "BEAT_2022's pin"),
                     (LOOP_LIBROSA, "only for the peak_pick cross-check; skipped when neither "
                                    "given nor in the mirror")):
        parser.add_argument(f"--librosa-{tag.removesuffix('.post1')}", dest=f"librosa_{tag}",
                            type=pathlib.Path, metavar="DIR",
                            help=f"folder holding librosa {tag}'s librosa/ package ({use}; "
                                 "default: extracted from the librosa mirror)")
    return vars(parser.parse_args())


def main():
    args = parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    checks = verify_upstream_blocks()

    joints, rows, pos_cm, audio = load_take()
    names = [j["name"] for j in joints]
    pos13_m = pos_cm[:, [names.index(n) for n in UPPER_BODY]] / 100.0

    with tempfile.TemporaryDirectory() as scratch:
        sources = {}
        for tag in (EMAGE_LIBROSA, BEAT_LIBROSA, LOOP_LIBROSA):
            given = args[f"librosa_{tag}"]
            if tag == LOOP_LIBROSA and given is None and not librosa_source.MIRROR.exists():
                sources[tag] = None
                continue
            sources[tag], line = librosa_source.resolve(given, tag, scratch)
            checks.append(line)
        (emage, emage_trace), (beat, beat_trace) = run_with_librosa([
            (sources[EMAGE_LIBROSA], EMAGE_LIBROSA, "emage_section", (pos13_m, audio)),
            (sources[BEAT_LIBROSA], BEAT_LIBROSA, "beat2022_section",
             (rows, audio, beat_slot_joint(joints)))])
        checks.append(check_peak_pick_against_loop(sources[LOOP_LIBROSA], {
            "emage envelope": (emage_trace["normalised_envelope"], emage_trace["peak_params"],
                               emage_trace["onset_frames"]),
            "beat2022 envelope": (beat_trace["normalised_envelope"], beat_trace["peak_params"],
                                  beat_trace["onset_frames"])}))
    kinetic = kinetic_section(pos13_m, pos_cm[:, 0] / 100.0)  # joint 0: Hips, the root

    source = dict(source_info(checks), bvh=BVH_PATH.name, bvh_sha256=sha256(BVH_PATH),
                  wav=WAV_PATH.name, wav_sha256=sha256(WAV_PATH))
    write_json(OUT / "zeggs_golden.json", dict(
        source=source, fps=FPS, frames=pos_cm.shape[0], audio_samples=len(audio), audio_sr=AUDIO_SR,
        emage=emage, beat2022=beat, kinetic=kinetic,
        positions_check=dict(frame=100, joint="RightHand", xyz_cm=pos_cm[100, names.index("RightHand")],
                             hips_xyz_cm=pos_cm[100, 0], head_xyz_cm=pos_cm[100, names.index("Head")])))

    frechet = frechet_section()
    fid_checks = [c for c in checks if c.startswith("fid_calculator")]
    write_json(OUT / "frechet_golden.json", dict(
        source=dict(source_info(fid_checks), commits={"PantoMatrix": COMMITS["PantoMatrix"]},
                    function="scripts/BEAT_2022/dataloaders/data_tools.py:416-482 "
                             "FIDCalculator.frechet_distance"),
        cases=frechet))

    print_summary(checks, emage, beat, kinetic, frechet)


def print_summary(checks, emage_out, beat_out, kinetic_out, frechet):
    print("\n".join(checks))
    print(f"emage:    score {emage_out['score']!r}  corrected {emage_out['score_corrected']!r}  "
          f"reversed {emage_out['reversed']!r}  onsets {len(emage_out['onset_frames'])}")
    print("          delayed " + "  ".join(f"{d}s {v!r}" for d, v in emage_out["delayed"].items()))
    print(f"          margins {emage_out['margins']}")
    print(f"beat2022: score {beat_out['score']!r}  reversed {beat_out['reversed']!r}  "
          f"onsets {len(beat_out['onset_raw'])}  minima {len(beat_out['pose_minima'])}  slot {beat_out['slot_joint']}")
    print("          delayed " + "  ".join(f"{d}s {v!r}" for d, v in beat_out["delayed"].items()))
    print(f"          margins {beat_out['margins']}")
    print(f"kinetic:  fid_k_delayed60 {kinetic_out['fid_k_delayed60']!r}  fid_k_self {kinetic_out['fid_k_self']!r}  "
          f"div_k_reference {kinetic_out['div_k_reference']!r}  div_k_delayed60 {kinetic_out['div_k_delayed60']!r}")
    print(f"          float64 path {kinetic_out['float64_path']}")
    for case, r in frechet.items():
        print(f"frechet {case}: {r['distance']!r}  (exact eigh {r['distance_exact_eigh']!r}, "
              f"eps fallback {r['eps_fallback']})")


if __name__ == "__main__":
    main()
