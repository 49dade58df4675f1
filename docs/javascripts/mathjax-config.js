// MathJax configuration for the equations written with pymdownx.arithmatex (generic mode).
//
// The renderer is served by the site itself: javascripts/tex-svg.js is MathJax 3.2.2's
// single-file component es5/tex-svg.js, unmodified, from the npm package mathjax@3.2.2
// (Apache License 2.0, https://www.mathjax.org). SVG output embeds its glyphs, so no font
// or extension is fetched at run time; 'autoload' and 'require' are removed so that an
// unknown macro shows as an error instead of a request for another file.
window.MathJax = {
  loader: { load: [] },
  tex: {
    inlineMath: [["\\(", "\\)"]],
    displayMath: [["\\[", "\\]"]],
    processEscapes: true,
    processEnvironments: true,
    packages: { "[-]": ["autoload", "require"] },
  },
  options: {
    ignoreHtmlClass: ".*|",
    processHtmlClass: "arithmatex",
  },
  svg: { fontCache: "global" },
};

// Material for MkDocs emits document$ on every page load (and on instant navigation).
document$.subscribe(() => {
  if (window.MathJax && MathJax.typesetPromise) {
    MathJax.startup.output.clearCache();
    MathJax.typesetClear();
    MathJax.texReset();
    MathJax.typesetPromise();
  }
});
